"""The two ways of bracketing Theorem 1's bounds: certified (planar arm) and sampled (others).

See :mod:`robotfb.theorem.conditions` for the verdict and :mod:`robotfb.theorem.certified`
for the enclosures.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from robotfb.sim.build import Setup
from robotfb.theorem import certified as C
from robotfb.theorem import invariance
from robotfb.theorem import planar2_loop as P
from robotfb.theorem.desired import desired_motion
from robotfb.theorem.verdict import Bracket, GainCheck, Progress, decide, fixed_kn_reason

#: box budgets of the branch-and-bound at effort 1 (rho_c, rho_o)
BOXES = (300_000, 200_000)
#: relative tolerances of the branch-and-bound (rho_c, rho_o) at effort 1; they follow the
#: effort (divided by it) unless a tolerance is given
TOLS = (2e-3, 1e-2)


def tolerances(effort: float, tol: float | None = None) -> tuple[float, float]:
    """The branch-and-bound's relative tolerances (rho_c, rho_o): ``tol`` for both when given,
    else :data:`TOLS` divided by ``effort``."""
    if tol is not None:
        return (float(tol), float(tol))
    return (TOLS[0] / effort, TOLS[1] / effort)


#: points of the desired motion (over the horizon) for the sampled zeta and states
SAMPLED_GRID = 500
#: the default sigma floor is this fraction below min(sigma_min(J(q0)), along the path), so
#: that q(0) and the path are strictly inside the region (not on its boundary)
FLOOR_MARGIN = 0.01


def sinusoid_of(traj: Any) -> tuple[tuple[float, ...], ...] | None:
    """``(center, amplitude, omega, phase, phase_tol)`` of a 2-D trajectory that is one sinusoid
    per axis (paper, circle, lissajous), or None."""
    from robotfb.trajectories.paper import PaperTrajectory
    from robotfb.trajectories.relative import CircleTrajectory, LissajousTrajectory

    if traj.n != 2:
        return None
    if isinstance(traj, PaperTrajectory):
        o = traj.options
        return (tuple(o.center), tuple(o.amplitude), tuple(o.omega), tuple(o.phase), (0.0,))
    if isinstance(traj, CircleTrajectory):
        r, w, i, j = traj.options.radius, traj._w, traj._i, traj._j
        c, a, ph = [0.0, 0.0], [r, r], [0.0, 0.0]
        c[i], c[j] = float(traj.x0[i]) - r, float(traj.x0[j])
        ph[i] = math.pi / 2  # r cos(w t) = r sin(w t + pi/2): pi/2 rounded, hence phase_tol
        return (tuple(c), tuple(a), (w, w), tuple(ph), (1e-15,))
    if isinstance(traj, LissajousTrajectory):
        a, w = traj._a[:, 0], traj._w[:, 0]
        return (tuple(map(float, traj.x0)), tuple(map(float, a)), tuple(map(float, w)),
                (0.0, 0.0), (0.0,))  # fmt: skip
    return None


def certified_reason(setup: Setup) -> str | None:
    """Why certified bounds are out of reach for this run (None: they are available)."""
    from robotfb.robots.planar2 import Planar2

    if not isinstance(setup.blocks.plant, Planar2):
        return f"no certified bounds for robot {setup.blocks.plant.name!r} (only planar2)"
    sin_ = sinusoid_of(setup.blocks.trajectory)
    if sin_ is None:
        return (
            f"no certified bounds for trajectory {setup.blocks.trajectory.name!r} "
            "(only paper, circle, lissajous in 2-D)"
        )
    if C.common_period(sin_[2]) is None:
        return "the trajectory's frequencies have no common period"
    return None


def plant2(setup: Setup, branch: float) -> P.Plant2:
    """The :class:`~robotfb.theorem.planar2_loop.Plant2` of a planar run."""
    m, g = setup.blocks.plant, setup.blocks.gains
    sin_ = sinusoid_of(setup.blocks.trajectory)
    assert sin_ is not None
    return P.Plant2(
        m.l1,
        m.l2,
        *m.p[:3],
        (float(m.Fd[0, 0]), float(m.Fd[1, 1])),
        float(g.alpha),
        (float(g.Kc[0]), float(g.Kc[1])),
        *sin_[:4],  # type: ignore[arg-type]
        branch,
        sin_[4][0],
    )


#: points per period at which the desired path is checked against the workspace
REACH_SAMPLES = 20_001


def _outside_workspace(setup: Setup, period: float) -> str | None:
    """Why the planar arm cannot follow ``xd`` (Assumption 2: ``qd = h(xd)`` exists), with the
    sampled point that proves it, or None when every sampled point is within reach."""
    m = setup.blocks.plant
    ts = np.linspace(0.0, period, REACH_SAMPLES)
    xd = np.asarray(setup.blocks.trajectory.derivatives(ts, 0)[0], float)
    r = np.hypot(xd[0], xd[1])
    outer, inner = m.l1 + m.l2, abs(m.l1 - m.l2)
    over, under = r - outer, inner - r
    i = int(np.argmax(np.maximum(over, under)))
    if not (over[i] > 0 or under[i] > 0):
        return None
    bound = f"> l1 + l2 = {outer:.4g}" if over[i] > 0 else f"< |l1 - l2| = {inner:.4g}"
    return (
        f"the desired path leaves the workspace (Assumption 2: qd = h(xd) must exist): "
        f"|xd(t = {ts[i]:.4g} s)| = {r[i]:.4g} m {bound} m"
    )


def _finite_gains(setup: Setup) -> None:
    g = setup.blocks.gains
    for k in ("alpha", "Ko1", "Ko2", "Ko3", "Kc"):
        v = np.abs(np.atleast_1d(getattr(g, k)))
        if not np.all(np.isfinite(v)) or v.max() > 1e100:
            from robotfb.errors import RobotfbError

            raise RobotfbError(
                f"[gains] {k} = {float(v.max()):g}: check-gains computes with gains up to 1e100 "
                "(alpha^2, kn rho^2 would overflow)"
            )


def certified_check(
    setup: Setup,
    *,
    radius: float | None,
    kn: float | None,
    sigma_floor: float | None,
    effort: float,
    sensitivity: bool,
    progress: Progress | None,
    tol: float | None = None,
) -> GainCheck:
    """Certified brackets for the planar arm on a sinusoid (see :mod:`certified`); ``tol``
    the branch-and-bound's relative tolerance (default: :func:`tolerances`)."""
    _finite_gains(setup)
    g = setup.blocks.gains
    reasons: list[str] = []
    sin_ = sinusoid_of(setup.blocks.trajectory)
    assert sin_ is not None
    period = float(C.common_period(sin_[2]) or 0.0)
    why_not = _outside_workspace(setup, period)
    if why_not is not None:
        return GainCheck("not applicable", [why_not], "certified", g.as_dict())
    qd0 = setup.blocks.plant.inverse_kinematics(
        setup.blocks.trajectory.derivatives(0.0, 0)[0], setup.initial.q0
    )
    branch = 1.0 if math.sin(qd0[1]) > 0 else -1.0
    p = plant2(setup, branch)
    lam = C.lambda_min_mass(p)
    pb = C.path_bounds(p, period)
    sig0 = P.sigma_min_J(p, P.cos(C._pt(setup.initial.q0[1])))
    sig0 = (float(sig0.lo[0]), float(sig0.hi[0]))
    spath = pb["sigma_path"]
    if sigma_floor is None:
        floor = min(sig0[0], spath[0]) * (1 - FLOOR_MARGIN)
        fsrc = f"default: {1 - FLOOR_MARGIN:g} min(sigma_min(J(q(0))), along the path)"
    else:
        floor, fsrc = float(sigma_floor), "--sigma-floor"
    if not floor > 0:
        return GainCheck(
            "not applicable",
            [
                f"Assumption 1 needs sigma_min(J) >= a floor > 0 on the region (floor {floor:.3g}"
                f", {fsrc}): the enclosure of sigma_min(J) along the desired path reaches "
                f"{spath[0]:.3g}, so the path comes arbitrarily close to a singularity"
            ],
            "certified",
            g.as_dict(),
        )
    iv = C.initial_values(
        p, setup.initial.q0, setup.initial.dq0, setup.initial.qh0, setup.initial.y0, g.Ko1, g.Ko3
    )
    lam1 = (0.5 * min(1.0, lam[0]), 0.5 * min(1.0, lam[1]))
    if radius is None:
        R2 = (iv["V0"][0] / lam1[1] * (1 - 1e-15), iv["V0"][1] / lam1[0] * (1 + 1e-15))
        rsrc = "(53)-(54): sqrt(V(0) / lambda_1)"
    else:
        R2 = (radius**2 * (1 - 1e-15), radius**2 * (1 + 1e-15))
        rsrc = "--radius"
    if not math.isfinite(R2[1]):
        reasons.append("the region is unbounded (R = inf): no finite rho_o")
    in_branch = math.sin(setup.initial.q0[1]) * branch > 0
    if not in_branch:
        reasons.append("q(0) is on the other inverse-kinematics branch than qd")
    if sig0[0] < floor:
        reasons.append(f"the region excludes q(0): sigma_min(J(q0)) = {sig0[1]:.4g} < floor")
    if spath[0] < floor:
        reasons.append("the region excludes part of the desired path (sigma floor above it)")
    if math.isfinite(R2[0]) and iv["z0"][1] > math.sqrt(R2[0]):
        reasons.append("||z(0)|| > R: the initial state is outside the region")
    if radius is not None and R2[0] < iv["V0"][1] / lam1[0]:
        reasons.append(
            "--radius is below sqrt(V(0) / lambda_1) of (53)-(54): the motion is not shown to "
            "stay in ||z|| <= R"
        )
    inv = invariance.check(p, period, floor, iv["V0"][1])
    if not inv.certified:
        reasons.append(inv.reason())  # type: ignore[arg-type]
    dom = C.q2_domain(p, floor)
    bounds = {
        "zeta_N1": Bracket(
            max(pb["zeta_N1"][0]), max(pb["zeta_N1"][1]), "interval enclosure, one period"
        ),
        "lambda_min(M)": Bracket(
            lam[0], lam[1], f"interval enclosure over q2; attained at q2 = {lam[2]:.4g}"
        ),
        "V(0)": Bracket(*iv["V0"], "(53), interval arithmetic at t = 0"),
        "zeta_P": Bracket(*iv["zeta_P"], "(47)"),
        "||z(0)||": Bracket(*iv["z0"], "(35)"),
        "R": Bracket(math.sqrt(R2[0]), math.sqrt(R2[1]), rsrc),
        "sigma_min(J(q0))": Bracket(*sig0, "at q(0)"),
        "sigma_min(J) on path": Bracket(*spath, "interval enclosure, one period"),
        "sqrt(2 V(0))": Bracket(inv.e_bound, inv.e_bound, "bound on ||e|| while V <= V(0)"),
        "R' (invariance)": Bracket(
            *inv.r_prime, "largest ||e|| keeping q in the region; lower: certified"
        ),
    }
    region: dict[str, Any] = {
        "period_s": period,
        "sigma_floor": floor,
        "sigma_floor_source": fsrc,
        "branch": "sin q2 > 0" if branch > 0 else "sin q2 < 0",
        "q2_domain": list(dom) if dom else None,
        "contains_q0": in_branch and sig0[0] >= floor,
        "invariance_certified": inv.certified,
        "reach_band_m": None if inv.band is None else list(inv.band),
    }
    wit: dict[str, Any] = {}
    if dom is None or not math.isfinite(R2[1]):
        if dom is None:
            reasons.append("the region is empty (no q2 above the sigma floor)")
        ro = rc = (0.0, math.inf)
    else:
        reg = C.Region(p, period, floor, R2, dom, C.kappa_bound())
        rc, ro, wit = _rhos(reg, effort, progress, tolerances(effort, tol))
        region["bnb_tolerance"] = list(tolerances(effort, tol))
        if sensitivity:
            region["sensitivity_note"] = "rho_c with the floor doubled and halved"
    bounds["rho_c"] = Bracket(*rc, "branch-and-bound, interval arithmetic; lower: witness")
    bounds["rho_o"] = Bracket(*ro, "branch-and-bound, interval arithmetic; lower: witness")
    z1 = pb["zeta_N1"]
    z2 = pb["zeta_N2"]
    bounds["zeta_N2"] = Bracket(max(z2[0]), max(z2[1]), "interval enclosure, one period")
    rows, kn_used, src, cert, verdict = decide(g, z1, z2, ro, rc, kn)
    kn_why = fixed_kn_reason(kn, rows, cert, verdict)
    if kn_why is not None:
        reasons.append(kn_why)
    if reasons and verdict == "pass":
        verdict = "inconclusive"
    out = GainCheck(verdict, reasons, "certified", g.as_dict(), bounds, rows, kn_used, src, cert)
    out.region, out.witnesses = region, wit
    out.region["zeta_N1_per_joint"] = [list(x) for x in zip(*z1, strict=True)]
    out.region["zeta_N2_per_joint"] = [list(x) for x in zip(*z2, strict=True)]
    if sensitivity and dom is not None and math.isfinite(R2[1]):
        out.sensitivity = _sensitivity(p, period, floor, R2, effort, sig0)
    return out


def _rhos(
    reg: C.Region, effort: float, progress: Progress | None, tols: tuple[float, float] = TOLS
) -> tuple[tuple[float, float], tuple[float, float], dict[str, Any]]:
    wit: dict[str, Any] = {}
    out = []
    for k, which in enumerate(("c", "o")):
        cb = None if progress is None else (lambda d, t, w=which: progress(f"rho_{w}", d, t))
        res, cert, state = C.bracket_rho(
            reg, which, tol=tols[k], max_boxes=int(BOXES[k] * effort), progress=cb
        )
        out.append((cert, res.upper))
        wit[f"rho_{which}"] = {
            "state": state,
            "certified_value": cert,
            "boxes": res.boxes,
            "converged": res.converged,
        }
    return out[0], out[1], wit


def _sensitivity(
    p: P.Plant2,
    period: float,
    floor: float,
    R2: tuple[float, float],
    effort: float,
    sig0: tuple[float, float],
) -> list[dict[str, Any]]:
    rows = []
    a = p.alpha
    for f in (2 * floor, 0.5 * floor):
        dom = C.q2_domain(p, f)
        if dom is None:
            continue
        reg = C.Region(p, period, f, R2, dom, C.kappa_bound())
        res, cert, _ = C.bracket_rho(reg, "c", tol=1e-2, max_boxes=int(60_000 * effort))
        rows.append(
            {
                "sigma_floor": f,
                "rho_c": [cert, res.upper],
                "Kc_needed_above": [a + cert**2 / (2 * a), a + res.upper**2 / (2 * a)],
                "contains_q0": sig0[0] >= f,
            }
        )
    return rows


def sampled_check(
    setup: Setup,
    why: str,
    *,
    samples: int,
    seed: int,
    radius: float | None,
    kn: float | None,
    sigma_floor: float | None,
) -> GainCheck:
    """Sampled lower bounds only (no PASS possible): robots or trajectories without enclosures."""
    from robotfb.theorem.sampled import initial_z, sample_rho

    _finite_gains(setup)
    g, n, model = setup.blocks.gains, setup.n, setup.blocks.model
    horizon = float(setup.config.simulation.duration)
    opts = setup.blocks.trajectory.options
    if opts is not None and hasattr(opts, "omega"):
        horizon = C.common_period(opts.omega) or horizon
    elif opts is not None and isinstance(getattr(opts, "period", None), float):
        horizon = float(opts.period)
    dm = desired_motion(
        model, setup.blocks.trajectory, setup.initial.q0, horizon, horizon / SAMPLED_GRID
    )
    zeta1 = np.abs(dm.qd2).max(axis=0)
    zeta2 = np.abs(dm.qd3).max(axis=0)
    rng = np.random.default_rng(seed)
    qs = np.vstack([dm.qd[:: max(len(dm.t) // 200, 1)], rng.uniform(-np.pi, np.pi, (200, n))])
    m1 = min(float(np.linalg.eigvalsh(model.mass(q))[0]) for q in qs)
    if not m1 > 0:
        from robotfb.errors import RobotfbError

        raise RobotfbError(f"robot {model.name!r}: the mass matrix is singular (min eig {m1:g})")
    z0, _ = initial_z(setup)
    m = z0.size - 3 * n
    e0, r0, qt0, s0 = z0[:m], z0[m : m + n], z0[m + n : m + 2 * n], z0[m + 2 * n :]
    zeta_p = float(np.sum(g.Ko3 * np.abs(qt0)) - qt0 @ dm.qd2[0])
    V0 = float(
        0.5 * (e0 @ e0 + r0 @ model.mass(setup.initial.q0) @ r0 + qt0 @ qt0 + s0 @ s0) + zeta_p
    )
    R_lo = math.sqrt(max(V0, 0.0) / (0.5 * min(1.0, m1))) if radius is None else float(radius)

    def sig(q: np.ndarray) -> float:
        return float(np.linalg.svd(model.kinematics(q)[1], compute_uv=False)[-1])

    spath = min(sig(q) for q in dm.qd[:: max(len(dm.t) // 500, 1)])
    floor = min(sig(setup.initial.q0), spath) if sigma_floor is None else float(sigma_floor)
    sr = sample_rho(setup, dm, min(R_lo, 1e150), floor, samples=samples, seed=seed)
    how = f"sampled ({samples} states, seed {seed}, + Nelder-Mead): a lower bound only"
    bounds = {
        "zeta_N1": Bracket(float(zeta1.max()), math.inf, f"sampled on [0, {horizon:.4g}] s"),
        "zeta_N2": Bracket(float(zeta2.max()), math.inf, f"sampled on [0, {horizon:.4g}] s"),
        "lambda_min(M)": Bracket(0.0, m1, "sampled minimum (an upper bound)"),
        "R": Bracket(R_lo, math.inf, "(53)-(54) with the sampled lambda_min (a lower bound)"),
        "rho_o": Bracket(sr.rho_o, math.inf, how),
        "rho_c": Bracket(sr.rho_c, math.inf, how),
    }
    z1 = (zeta1.tolist(), [math.inf] * n)
    z2 = (zeta2.tolist(), [math.inf] * n)
    rows, kn_used, src, cert, verdict = decide(
        g, z1, z2, (sr.rho_o * (1 - 1e-9), math.inf), (sr.rho_c * (1 - 1e-9), math.inf), kn
    )
    reasons = [why + ": sampled bounds only (lower bounds), so never PASS"]
    kn_why = fixed_kn_reason(kn, rows, cert, verdict)
    if kn_why is not None:
        reasons.append(kn_why)
    if m != n:
        reasons.append(
            f"task dimension {m} != {n} joints: Theorem 1 assumes a square J, so at best "
            "INCONCLUSIVE (the rows use the controller's pseudo-inverse)"
        )
        if verdict == "fail":
            reasons.append("the sampled lower bounds already fail the rows")
        verdict = "inconclusive"
    out = GainCheck(verdict, reasons, "sampled", g.as_dict(), bounds, rows, kn_used, src, cert)
    out.region = {"sigma_floor": floor, "horizon_s": horizon, "valid_samples": sr.valid}
    out.witnesses = {"rho_o": {"state": sr.state_o}, "rho_c": {"state": sr.state_c}}
    return out
