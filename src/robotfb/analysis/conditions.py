"""The sufficient gain conditions of Theorem 1: (48), (51), (52) and alpha > 1/(2 kn).

For a run configuration (robot, trajectory, gains, initial conditions) this module computes:

* ``zeta_N1_i = max |qd_i''|``, ``zeta_N2_i = max |qd_i'''|`` over the duration, on the desired
  joint motion (:mod:`robotfb.analysis.desired`), for (48):
  ``Ko3_i >= zeta_N1_i + zeta_N2_i / alpha``;
* the region ``||z|| <= R`` that the initial conditions define through (53)-(54): with
  ``V = 1/2 e'e + 1/2 r'M r + 1/2 qt'qt + 1/2 s's + P`` and ``P(0) = zeta_P`` of (47),
  ``lambda_1 ||z||^2 <= V(t) <= V(0)`` with ``lambda_1 = 1/2 min(1, min eig M)``, so
  ``R = sqrt(V(0) / lambda_1)``;
* sampled estimates of ``rho_o = sup ||Nb|| / ||z||`` (44) and ``rho_c = sup ||Omega2|| / ||z||``
  (34) over that region: random states ``z = [e; r; qt; s]`` along the desired motion, the best
  of them refined by a local (Nelder-Mead) maximisation. They are *lower bounds* of the true
  suprema. Assumption 1 keeps J away from singularities, where both ratios are unbounded
  (they grow with ||J^{-1}||): the region also requires ``sigma_min(J(q)) >= sigma_floor``,
  by default half the smallest singular value of J along the desired motion;
* the interval of ``kn`` satisfying (51) ``lambda_min(Ko2) >= alpha (alpha + kn rho_o^2)``,
  (52) ``lambda_min(Kc) >= alpha + kn rho_c^2`` and ``alpha > 1/(2 kn)``.

The conditions are sufficient, not necessary: gains that fail them may still converge.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from robotfb.analysis.desired import DesiredMotion, desired_motion
from robotfb.robots.base import Array
from robotfb.sim.build import Setup


@dataclass
class Condition:
    """One row of the check: ``lhs >= rhs`` (or ``lhs > rhs``), its margin and verdict."""

    name: str
    equation: str
    lhs: float
    rhs: float
    holds: bool
    strict: bool = False

    @property
    def margin(self) -> float:
        """``lhs - rhs``."""
        return self.lhs - self.rhs


@dataclass
class Bounds:
    """Sampled bounds of the closed loop over the region ||z|| <= radius."""

    radius: float
    radius_source: str
    z0: float
    V0: float
    zeta_P: float
    lambda_1: float
    mass_eig: tuple[float, float]
    rho_o: float
    rho_c: float
    sigma_floor: float
    sigma_path: float
    samples: int
    valid_samples: int
    seed: int
    local_evaluations: int


@dataclass
class GainCheck:
    """The whole check: bounds, every condition, the feasible kn interval, the verdict."""

    gains: dict[str, Any]
    zeta_N1: list[float]
    zeta_N2: list[float]
    bounds: Bounds
    kn: float
    kn_source: str
    kn_interval: tuple[float, float] | None
    conditions: list[Condition] = field(default_factory=list)

    @property
    def holds(self) -> bool:
        """True when every condition holds."""
        return all(c.holds for c in self.conditions)

    def as_dict(self) -> dict[str, Any]:
        """Plain values for JSON."""
        return {
            "holds": self.holds,
            "gains": self.gains,
            "zeta_N1": self.zeta_N1,
            "zeta_N2": self.zeta_N2,
            "bounds": asdict(self.bounds),
            "bounds_note": "rho_o, rho_c are sampled estimates: lower bounds of the true suprema",
            "kn": self.kn,
            "kn_source": self.kn_source,
            "kn_interval": list(self.kn_interval) if self.kn_interval else None,
            "conditions": [
                {
                    "name": c.name,
                    "equation": c.equation,
                    "lhs": c.lhs,
                    "rhs": c.rhs,
                    "margin": c.margin,
                    "holds": c.holds,
                }
                for c in self.conditions
            ],
        }


# ----------------------------------------------------------------------------------------------
# closed-loop terms at a state given by z


@dataclass(frozen=True)
class LoopState:
    """A closed-loop state built from ``z = [e; r; qt; s]`` at time ``t``."""

    t: float
    q: Array
    dq: Array
    qh: Array
    dqh: Array
    z: Array


def state_from(setup: Setup, t: float, q: Array, r: Array, qt: Array, s: Array) -> LoopState:
    """The state with joint position ``q`` and errors ``r`` (28), ``qt`` (26), ``s`` (36)."""
    alpha = setup.gains.alpha
    xd, xd1 = setup.trajectory.derivatives(t, 1)
    x, J = setup.model.kinematics(q)
    e = setup.controller.task_error(xd, x)
    dq = setup.controller.task_solve(J, xd1 + alpha * e) - r  # (28)
    qh = q - qt  # (26)
    dqh = dq - (s - alpha * qt)  # (36): qt' = s - alpha qt
    return LoopState(t, q, dq, qh, dqh, np.concatenate([e, r, qt, s]))


def loop_terms(setup: Setup, st: LoopState) -> tuple[Array, Array]:
    """``(N, Omega2)`` at a state: N of (41) with the controller's torque, Omega2 of (33)."""
    ctrl, m = setup.controller, setup.model
    ctx = ctrl.context(st.t, st.q)
    tau = ctrl.torque(ctx, st.q, st.qh, st.dqh)
    N = setup.plant.forward_dynamics(st.q, st.dq, tau)  # M^{-1}[tau - Vm q' - G - Fd q']
    qt_dot = st.dq - st.dqh
    alpha = setup.gains.alpha
    M = m.mass(st.q)
    # (33): M W_J(q, qt')(xd' + alpha e) - alpha M qt' + Vm(q, qt') J^{-1}(xd' + alpha e) + Fd qt'
    wj = -ctrl.task_solve(ctx.J, m.jacobian_dot(st.q, qt_dot) @ ctx.w)
    omega2 = M @ (wj - alpha * qt_dot) + m.coriolis(st.q, qt_dot) @ ctx.w + m.Fd @ qt_dot
    return N, omega2


# ----------------------------------------------------------------------------------------------
# the region of (53)-(54)


def initial_z(setup: Setup) -> tuple[Array, Array]:
    """``z(0) = [e; r; qt; s]`` (35) from the initial conditions, and ``qt'(0)``."""
    g, q0, dq0 = setup.gains, setup.q0, setup.dq0
    xd, xd1 = setup.trajectory.derivatives(0.0, 1)
    x, J = setup.model.kinematics(q0)
    e0 = setup.controller.task_error(xd, x)
    r0 = setup.controller.task_solve(J, xd1 + g.alpha * e0) - dq0
    qt0 = q0 - setup.qh0
    dqh0 = setup.y0 + g.Ko1 * qt0 + g.Kc * q0  # (24)
    qt_dot0 = dq0 - dqh0
    s0 = qt_dot0 + g.alpha * qt0  # (36)
    return np.concatenate([e0, r0, qt0, s0]), qt_dot0


def _ratios(setup: Setup, st: LoopState, Nd: Array) -> tuple[float, float]:
    nz = float(np.linalg.norm(st.z))
    if nz == 0.0:
        return 0.0, 0.0
    N, om2 = loop_terms(setup, st)
    return float(np.linalg.norm(N - Nd)) / nz, float(np.linalg.norm(om2)) / nz


def check_gains(
    setup: Setup,
    *,
    samples: int = 2000,
    seed: int = 0,
    radius: float | None = None,
    kn: float | None = None,
    grid_step: float = 0.01,
    local_starts: int = 4,
    local_evals: int = 300,
    motion: DesiredMotion | None = None,
    sigma_floor: float | None = None,
) -> GainCheck:
    """Evaluate every condition of Theorem 1 for a built run (see the module docstring).

    Parameters
    ----------
    setup : Setup
        The run (robot, trajectory, gains, initial conditions, duration).
    samples : int
        Random states drawn in the region for the rho estimates.
    seed : int
        Seed of the sampling (the result is reproducible).
    radius : float, optional
        Region radius R; default: derived from the initial conditions by (53)-(54).
    kn : float, optional
        The damping constant of (58); default: inside the feasible interval if there is one
        (its geometric middle), else just above ``1/(2 alpha)``, the value kindest to (51)-(52).
    grid_step : float
        Time step of the desired-motion grid for zeta_N1, zeta_N2, s.
    local_starts, local_evals : int
        Number of best samples refined by Nelder-Mead, and evaluations per refinement.
    motion : DesiredMotion, optional
        A precomputed desired motion (for repeated checks of the same run).
    sigma_floor : float, optional
        Smallest singular value of J allowed in the region (Assumption 1), m/rad; default half
        the smallest one along the desired motion.
    """
    from scipy.optimize import minimize

    g, n = setup.gains, setup.n
    dur = setup.config.simulation.duration
    dm = motion or desired_motion(setup.model, setup.trajectory, setup.q0, dur, grid_step)
    zeta1 = np.abs(dm.qd2).max(axis=0)
    zeta2 = np.abs(dm.qd3).max(axis=0)

    rng = np.random.default_rng(seed)
    # mass-matrix eigenvalue range over the desired motion and random configurations
    qs = np.vstack([dm.qd[:: max(len(dm.t) // 200, 1)], rng.uniform(-np.pi, np.pi, (200, n))])
    eigs = np.array([np.linalg.eigvalsh(setup.model.mass(q))[[0, -1]] for q in qs])
    m1, m2 = float(eigs[:, 0].min()), float(eigs[:, 1].max())
    lam1 = 0.5 * min(1.0, m1)

    z0, _ = initial_z(setup)
    e0, r0, qt0, s0 = np.split(z0, 4)
    Nd0 = dm.qd2[0]
    zeta_P = float(np.sum(g.Ko3 * np.abs(qt0)) - qt0 @ Nd0)  # (47)
    V0 = float(
        0.5 * e0 @ e0
        + 0.5 * r0 @ setup.model.mass(setup.q0) @ r0
        + 0.5 * qt0 @ qt0
        + 0.5 * s0 @ s0
        + zeta_P
    )  # (53) at t = 0 with P(0) = zeta_P
    R = math.sqrt(V0 / lam1) if radius is None else float(radius)
    R_src = "(53)-(54): sqrt(V(0) / lambda_1)" if radius is None else "--radius"

    sig_path = min(
        float(np.linalg.svd(setup.model.kinematics(q)[1], compute_uv=False)[-1])
        for q in dm.qd[:: max(len(dm.t) // 500, 1)]
    )
    floor = 0.5 * sig_path if sigma_floor is None else float(sigma_floor)

    def make(i: int, p: Array) -> tuple[LoopState, Array] | None:
        """State at grid point i from p = [dq (offset of q from qd); r; qt; s], inside ||z||<=R."""
        t = float(dm.t[i])
        q = dm.qd[i] + p[:n]
        _, J = setup.model.kinematics(q)
        if np.linalg.svd(J, compute_uv=False)[-1] < floor:
            return None
        rest = p[n:]
        st = state_from(setup, t, q, rest[:n], rest[n : 2 * n], rest[2 * n :])
        nz = np.linalg.norm(st.z)
        if nz > R:
            # shrink (r, qt, s) into the ball; reject if e alone is already outside
            ne = np.linalg.norm(st.z[:n])
            if ne >= R:
                return None
            scale = math.sqrt(R**2 - ne**2) / max(np.linalg.norm(rest), 1e-300)
            rest = rest * scale
            st = state_from(setup, t, q, rest[:n], rest[n : 2 * n], rest[2 * n :])
        return st, dm.qd2[i]

    best_o: list[tuple[float, int, Array]] = []
    best_c: list[tuple[float, int, Array]] = []
    valid = 0
    rho_o = rho_c = 0.0
    spread = min(R, np.pi)
    for _ in range(samples):
        i = int(rng.integers(len(dm.t)))
        # joint offset: mostly near the desired motion, sometimes anywhere in a +-pi box
        dq_off = rng.uniform(-1, 1, n) * (spread * rng.uniform() ** 2)
        direction = rng.standard_normal(3 * n)
        direction /= np.linalg.norm(direction)
        p = np.concatenate([dq_off, direction * R * rng.uniform()])
        made = make(i, p)
        if made is None:
            continue
        valid += 1
        ro, rc = _ratios(setup, *made)
        best_o.append((ro, i, p))
        best_c.append((rc, i, p))
        rho_o, rho_c = max(rho_o, ro), max(rho_c, rc)

    evals = 0
    for which, pool in ((0, best_o), (1, best_c)):
        pool.sort(key=lambda item: -item[0])
        for _, i, p in pool[:local_starts]:

            def objective(pp: Array, i: int = i, which: int = which) -> float:
                made = make(i, pp)
                return 0.0 if made is None else -_ratios(setup, *made)[which]

            res = minimize(
                objective,
                p,
                method="Nelder-Mead",
                options={"maxfev": local_evals, "xatol": 1e-6, "fatol": 1e-9},
            )
            evals += int(res.nfev)
            made = make(i, res.x)
            if made is not None:
                ro, rc = _ratios(setup, *made)
                rho_o, rho_c = max(rho_o, ro), max(rho_c, rc)

    bounds = Bounds(
        radius=R,
        radius_source=R_src,
        z0=float(np.linalg.norm(z0)),
        V0=V0,
        zeta_P=zeta_P,
        lambda_1=lam1,
        mass_eig=(m1, m2),
        rho_o=rho_o,
        rho_c=rho_c,
        sigma_floor=floor,
        sigma_path=sig_path,
        samples=samples,
        valid_samples=valid,
        seed=seed,
        local_evaluations=evals,
    )
    return evaluate(setup, zeta1, zeta2, bounds, kn)


def kn_interval(
    alpha: float, ko2_min: float, kc_min: float, rho_o: float, rho_c: float
) -> tuple[float, float] | None:
    """The kn with alpha > 1/(2 kn), (51) and (52): ``(lo, hi]``, or None when empty."""
    lo = 1.0 / (2.0 * alpha)
    hi51 = (ko2_min / alpha - alpha) / rho_o**2 if rho_o > 0 else math.inf
    hi52 = (kc_min - alpha) / rho_c**2 if rho_c > 0 else math.inf
    if ko2_min < alpha**2 or kc_min < alpha:
        return None
    hi = min(hi51, hi52)
    return (lo, hi) if hi > lo else None


def evaluate(
    setup: Setup, zeta1: Array, zeta2: Array, bounds: Bounds, kn: float | None = None
) -> GainCheck:
    """Every condition for given bounds (no sampling: cheap)."""
    g = setup.gains
    a = g.alpha
    ko2_min, kc_min = float(g.Ko2.min()), float(g.Kc.min())
    interval = kn_interval(a, ko2_min, kc_min, bounds.rho_o, bounds.rho_c)
    if kn is not None:
        kn_used, src = float(kn), "--kn"
    elif interval is not None:
        lo, hi = interval
        kn_used = math.sqrt(lo * hi) if math.isfinite(hi) else 2 * lo
        src = "middle (geometric) of the feasible interval"
    else:
        kn_used, src = 1.01 / (2 * a), "no feasible kn: just above 1/(2 alpha)"
    conds = []
    for i in range(setup.n):
        rhs = float(zeta1[i] + zeta2[i] / a)
        conds.append(
            Condition(
                f"(48) joint {i + 1}",
                "Ko3_i >= zeta_N1_i + zeta_N2_i / alpha",
                float(g.Ko3[i]),
                rhs,
                bool(g.Ko3[i] >= rhs),
            )
        )
    rhs51 = a * (a + kn_used * bounds.rho_o**2)
    conds.append(
        Condition(
            "(51)",
            "lambda_min(Ko2) >= alpha (alpha + kn rho_o^2)",
            ko2_min,
            rhs51,
            ko2_min >= rhs51,
        )
    )
    rhs52 = a + kn_used * bounds.rho_c**2
    conds.append(
        Condition("(52)", "lambda_min(Kc) >= alpha + kn rho_c^2", kc_min, rhs52, kc_min >= rhs52)
    )
    conds.append(
        Condition(
            "alpha > 1/(2 kn)",
            "alpha > 1 / (2 kn)",
            a,
            1 / (2 * kn_used),
            a > 1 / (2 * kn_used),
            strict=True,
        )
    )
    dev = float(np.abs(g.Ko2 - a * (g.Ko1 - a)).max())
    conds.append(
        Condition(
            "Ko2 = alpha (Ko1 - alpha I)",
            "|Ko2 - alpha (Ko1 - alpha I)| = 0",
            0.0 - dev,  # not -dev: no "-0" in the table
            0.0,
            dev <= 1e-9 * max(1.0, float(np.abs(g.Ko2).max())),
        )
    )
    pd = float(min(g.alpha, g.Ko1.min(), g.Ko2.min(), g.Ko3.min(), g.Kc.min()))
    conds.append(
        Condition(
            "positive definite",
            "min over alpha, Ko1, Ko2, Ko3, Kc > 0",
            pd,
            0.0,
            pd > 0,
            strict=True,
        )
    )
    return GainCheck(
        gains=g.as_dict(),
        zeta_N1=zeta1.tolist(),
        zeta_N2=zeta2.tolist(),
        bounds=bounds,
        kn=kn_used,
        kn_source=src,
        kn_interval=interval,
        conditions=conds,
    )


# ----------------------------------------------------------------------------------------------
# suggestions


@dataclass
class Suggestion:
    """Gains found by :func:`suggest_gains` and the check that confirms them (or not)."""

    gains: dict[str, float | list[float]]
    check: GainCheck
    iterations: int
    margin: float
    found: bool
    note: str

    def toml(self) -> str:
        """A ``[gains]`` table ready to paste into a configuration."""

        def val(v: Any) -> str:  # shortest text that reads back as the same float
            if isinstance(v, list):
                return "[" + ", ".join(repr(float(x)) for x in v) + "]"
            return repr(float(v))

        lines = [f"# gains suggested by robotfb check-gains --suggest (margin {self.margin:g})"]
        lines.append("[gains]")
        for k in ("alpha", "Ko1", "Ko3", "Kc"):
            lines.append(f"{k} = {val(self.gains[k])}")
        lines.append(f"# Ko2 = alpha (Ko1 - alpha I) = {val(self.gains['Ko2'])}, derived")
        return "\n".join(lines)


def _with_gains(setup: Setup, gains: dict[str, Any]) -> Setup:
    from robotfb.sim.build import build

    data = setup.config.model_dump(exclude_unset=True)
    data["gains"] = gains
    cfg = type(setup.config).model_validate(data)
    return build(cfg)


#: alpha values tried by ``--search-alpha`` (and the configured one), 1/s
ALPHA_GRID = (0.25, 0.35, 0.5, 0.7, 1.0, 1.4, 2.0, 2.8, 4.0, 5.6, 8.0)


def suggest_gains(
    setup: Setup,
    *,
    alphas: Sequence[float] | None = None,
    margin: float = 0.1,
    search_alpha: bool = False,
    max_iter: int = 8,
    samples: int = 1000,
    seed: int = 0,
    radius: float | None = None,
) -> Suggestion:
    """Smallest gains satisfying every condition with a relative ``margin``.

    For a fixed alpha (the configured one, or each of a grid when ``search_alpha``), iterate:
    estimate the bounds with the current gains, then set ``kn = (1 + margin) / (2 alpha)`` (the
    smallest kn allowed, which makes (51)-(52) cheapest) and::

        Ko3_i = (1 + margin) (zeta_N1_i + zeta_N2_i / alpha)        (48)
        Ko2   = (1 + margin) alpha (alpha + kn rho_o^2)             (51),  Ko1 = Ko2/alpha + alpha
        Kc    = (1 + margin) (alpha + kn rho_c^2)                   (52)

    until the check of the new gains passes. The bounds depend on the gains (rho_o through Kc
    in the torque, R through the initial velocity estimate ``qh'(0) = y0 + Ko1 qt(0) + Kc q0``),
    so the iteration may not settle; then ``found`` is False and ``note`` says why.
    ``alphas`` replaces :data:`ALPHA_GRID` as the values tried with ``search_alpha``. Among the
    alphas that succeed, the one with the smallest max(Kc, Ko1) wins.
    """
    grid = ALPHA_GRID if alphas is None else tuple(alphas)
    tried = [setup.gains.alpha]
    if search_alpha:
        tried = sorted(set(tried) | {float(a) for a in grid})
    best: Suggestion | None = None
    for a in tried:
        sug = _suggest_for_alpha(setup, a, margin, max_iter, samples, seed, radius)
        key = lambda s: (not s.found, max(np.max(s.gains["Kc"]), np.max(s.gains["Ko1"])))
        if best is None or key(sug) < key(best):
            best = sug
    assert best is not None
    return best


def _suggest_for_alpha(
    setup: Setup,
    alpha: float,
    margin: float,
    max_iter: int,
    samples: int,
    seed: int,
    radius: float | None,
) -> Suggestion:
    g = setup.gains
    cur = {"alpha": alpha, "Ko1": g.Ko1.tolist(), "Ko3": g.Ko3.tolist(), "Kc": g.Kc.tolist()}
    if alpha != g.alpha:
        cur["Ko1"] = [max(k, alpha + 1e-3) for k in cur["Ko1"]]
    cur = _round(cur)
    dur = setup.config.simulation.duration
    motion = desired_motion(setup.model, setup.trajectory, setup.q0, dur)
    k = 1.0 + margin
    kn = k / (2 * alpha)
    check: GainCheck | None = None
    radii = []
    for it in range(1, max_iter + 1):
        st = _with_gains(setup, cur)
        check = check_gains(st, samples=samples, seed=seed, radius=radius, kn=kn, motion=motion)
        radii.append(check.bounds.radius)
        if check.holds and it > 1:
            return Suggestion(
                cur, check, it, margin, True, f"all conditions hold with kn = {kn:.4g}"
            )
        b = check.bounds
        if not (math.isfinite(b.rho_o) and math.isfinite(b.rho_c) and b.rho_o < 1e12):
            break
        ko2 = k * alpha * (alpha + kn * b.rho_o**2)
        cur = _round(
            {
                "alpha": alpha,
                "Ko1": float(ko2 / alpha + alpha),
                "Ko3": [
                    float(k * (z1 + z2 / alpha))
                    for z1, z2 in zip(check.zeta_N1, check.zeta_N2, strict=True)
                ],
                "Kc": float(k * (alpha + kn * b.rho_c**2)),
            }
        )
    assert check is not None
    grow = len(radii) > 1 and radii[-1] > 1.5 * radii[0]
    note = f"no gains found in {max_iter} iterations" + (
        f": the region grows with the gains (R {radii[0]:.3g} -> {radii[-1]:.3g}), because "
        "qh'(0) = y0 + Ko1 qt(0) + Kc q(0); start the observer at rest "
        '([initial] observer_init = "at-rest") or pass --radius'
        if grow
        else ""
    )
    return Suggestion(cur, check, max_iter, margin, False, note)


def _round(g: dict[str, Any]) -> dict[str, Any]:
    """Round up to 4 significant digits (rounding up keeps the conditions satisfied)."""

    def up(x: float) -> float:
        if x <= 0:
            return x
        p = 10 ** (math.floor(math.log10(x)) - 3)
        return float(f"{math.ceil(x / p - 1e-9) * p:.4g}")  # k p with 4 digits, exactly

    out: dict[str, Any] = {}
    g = {k: v for k, v in g.items() if k != "Ko2"}
    for key, v in g.items():
        out[key] = (
            [up(float(x)) for x in v]
            if isinstance(v, list)
            else (float(v) if key == "alpha" else up(float(v)))
        )
    out["Ko2"] = (
        [round(out["alpha"] * (k - out["alpha"]), 12) for k in out["Ko1"]]
        if isinstance(out["Ko1"], list)
        else round(out["alpha"] * (out["Ko1"] - out["alpha"]), 12)
    )
    return out
