"""Sampled (lower) estimates of rho_o and rho_c for robots without certified bounds.

Random states ``z = [e; r; qt; s]`` (e of the task dimension m, the others of n joints) along the
desired motion, inside ``||z|| <= R`` and above the sigma floor, the best refined by Nelder-Mead.
Each value is the ratio at an admissible state, so the maxima are *lower bounds* of the suprema
(up to float evaluation); they can show a condition failing, never holding.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from robotfb.robots.base import Array
from robotfb.sim.build import Setup
from robotfb.theorem.desired import DesiredMotion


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
    alpha = setup.blocks.gains.alpha
    xd, xd1 = setup.blocks.trajectory.derivatives(t, 1)
    x, J = setup.blocks.model.kinematics(q)
    e = setup.blocks.controller.task_error(xd, x)
    dq = setup.blocks.controller.task_solve(J, xd1 + alpha * e) - r  # (28)
    qh = q - qt  # (26)
    dqh = dq - (s - alpha * qt)  # (36): qt' = s - alpha qt
    return LoopState(t, q, dq, qh, dqh, np.concatenate([e, r, qt, s]))


def loop_terms(setup: Setup, st: LoopState) -> tuple[Array, Array]:
    """``(N, Omega2)`` at a state: N of (41) with the controller's torque, Omega2 of (33)."""
    ctrl, m = setup.blocks.controller, setup.blocks.model
    ctx = ctrl.context(st.t, st.q)
    tau = ctrl.torque(ctx, st.q, st.qh, st.dqh)
    N = setup.blocks.plant.forward_dynamics(st.q, st.dq, tau)  # M^{-1}[tau - Vm q' - G - Fd q']
    qt_dot = st.dq - st.dqh
    alpha = setup.blocks.gains.alpha
    M = m.mass(st.q)
    # (33): M W_J(q, qt')(xd' + alpha e) - alpha M qt' + Vm(q, qt') J^{-1}(xd' + alpha e) + Fd qt'
    wj = -ctrl.task_solve(ctx.J, m.jacobian_dot(st.q, qt_dot) @ ctx.w)
    omega2 = M @ (wj - alpha * qt_dot) + m.coriolis(st.q, qt_dot) @ ctx.w + m.Fd @ qt_dot
    return N, omega2


def initial_z(setup: Setup) -> tuple[Array, Array]:
    """``z(0) = [e; r; qt; s]`` (35) from the initial conditions, and ``qt'(0)``."""
    g, q0, dq0 = setup.blocks.gains, setup.initial.q0, setup.initial.dq0
    xd, xd1 = setup.blocks.trajectory.derivatives(0.0, 1)
    x, J = setup.blocks.model.kinematics(q0)
    e0 = setup.blocks.controller.task_error(xd, x)
    r0 = setup.blocks.controller.task_solve(J, xd1 + g.alpha * e0) - dq0
    qt0 = q0 - setup.initial.qh0
    dqh0 = setup.initial.y0 + g.Ko1 * qt0 + g.Kc * q0  # (24)
    qt_dot0 = dq0 - dqh0
    s0 = qt_dot0 + g.alpha * qt0  # (36)
    return np.concatenate([e0, r0, qt0, s0]), qt_dot0


@dataclass
class SampledRho:
    """Best ratios found and the states that give them."""

    rho_o: float
    rho_c: float
    state_o: dict[str, list[float]] | None
    state_c: dict[str, list[float]] | None
    samples: int
    valid: int
    evaluations: int


def _ratios(setup: Setup, st: LoopState, Nd: Array) -> tuple[float, float]:
    nz = float(np.linalg.norm(st.z))
    if not nz > 0.0:
        return 0.0, 0.0
    N, om2 = loop_terms(setup, st)
    ro, rc = float(np.linalg.norm(N - Nd)) / nz, float(np.linalg.norm(om2)) / nz
    return (ro if math.isfinite(ro) else 0.0), (rc if math.isfinite(rc) else 0.0)


def _as_state(st: LoopState, n: int) -> dict[str, list[float]]:
    m = st.z.size - 3 * n
    z = st.z
    return {
        "t": [st.t],
        "q": st.q.tolist(),
        "r": z[m : m + n].tolist(),
        "qt": z[m + n : m + 2 * n].tolist(),
        "s": z[m + 2 * n :].tolist(),
    }


def sample_rho(
    setup: Setup,
    dm: DesiredMotion,
    R: float,
    floor: float,
    *,
    samples: int,
    seed: int,
    local_starts: int = 4,
    local_evals: int = 300,
) -> SampledRho:
    """Lower estimates of rho_o and rho_c over ``||z|| <= R``, ``sigma_min(J) >= floor``."""
    from scipy.optimize import minimize

    n = setup.n
    rng = np.random.default_rng(seed)

    def make(i: int, p: Array) -> tuple[LoopState, Array] | None:
        t = float(dm.t[i])
        q = dm.qd[i] + p[:n]
        _, J = setup.blocks.model.kinematics(q)
        if np.linalg.svd(J, compute_uv=False)[-1] < floor:
            return None
        rest = p[n:]
        st = state_from(setup, t, q, rest[:n], rest[n : 2 * n], rest[2 * n :])
        if np.linalg.norm(st.z) > R:
            m = st.z.size - 3 * n
            ne = np.linalg.norm(st.z[:m])
            if ne >= R:
                return None
            rest = rest * (math.sqrt(R**2 - ne**2) * (1 - 1e-9) / max(np.linalg.norm(rest), 1e-300))
            st = state_from(setup, t, q, rest[:n], rest[n : 2 * n], rest[2 * n :])
        return st, dm.qd2[i]

    best: list[list[tuple[float, int, Array]]] = [[], []]
    top: list[tuple[float, LoopState | None]] = [(0.0, None), (0.0, None)]
    valid = 0
    spread = min(R, np.pi)
    with np.errstate(all="ignore"):
        for _ in range(samples):
            i = int(rng.integers(len(dm.t)))
            dq_off = rng.uniform(-1, 1, n) * (spread * rng.uniform() ** 2)
            direction = rng.standard_normal(3 * n)
            direction /= np.linalg.norm(direction)
            p = np.concatenate([dq_off, direction * min(R, 1e150) * rng.uniform()])
            made = make(i, p)
            if made is None:
                continue
            valid += 1
            vals = _ratios(setup, *made)
            for k in range(2):
                best[k].append((vals[k], i, p))
                if vals[k] > top[k][0]:
                    top[k] = (vals[k], made[0])
        evals = 0
        for k in range(2):
            best[k].sort(key=lambda item: -item[0])
            for _, i, p in best[k][:local_starts]:

                def objective(pp: Array, i: int = i, k: int = k) -> float:
                    made = make(i, pp)
                    return 0.0 if made is None else -_ratios(setup, *made)[k]

                res = minimize(
                    objective,
                    p,
                    method="Nelder-Mead",
                    options={"maxfev": local_evals, "xatol": 1e-6, "fatol": 1e-9},
                )
                evals += int(res.nfev)
                made = make(i, res.x)
                if made is not None:
                    v = _ratios(setup, *made)[k]
                    if v > top[k][0]:
                        top[k] = (v, made[0])
    so, sc = (None if s is None else _as_state(s, n) for _, s in top)
    return SampledRho(top[0][0], top[1][0], so, sc, samples, valid, evals)
