"""A straightforward numpy loop of the paper scenario: the baseline of issue 6's speed-up.

The same blocks (planar2, the paper trajectory, the model-free observer, controller (37), RK4)
driven the obvious way: the trajectory evaluated at every step, ``np.linalg.solve`` and
``np.linalg.svd`` for J, no precomputation. It is slower than robotfb's own reference loop
(``[simulation] engine = "reference"``), which evaluates the trajectory once on the whole grid
and calls LAPACK directly; both are reported by ``bench.py``. It is checked against the
reference loop before it is timed.
"""

from __future__ import annotations

import math
import time

import numpy as np

from robotfb.config import RunConfig
from robotfb.sim.build import build


def plain_loop(duration: float = 60.0, dt: float = 1e-3) -> tuple[np.ndarray, float]:
    """Run the paper scenario; returns (e at every sample, wall time of the loop in s)."""
    s = build(RunConfig.model_validate({"simulation": {"duration": duration, "dt": dt}}))
    robot, traj, obs, g = s.blocks.plant, s.blocks.trajectory, s.blocks.observer, s.blocks.gains
    alpha, Kc = g.alpha, g.Kc
    n_steps = math.floor(duration / dt + 1e-9)
    q, v = s.initial.q0.copy(), s.initial.dq0.copy()
    state = obs.init(q, s.initial.qh0, s.initial.y0)
    P = obs.params
    es = np.empty((n_steps + 1, 2))
    t0 = time.perf_counter()
    for k in range(n_steps + 1):
        t = k * dt
        xd, xd1, xd2 = traj.derivatives(t, 2)
        x, J = robot.kinematics(q)
        sv = np.linalg.svd(J, compute_uv=False)
        if sv[-1] <= sv[0] / 1e4:
            raise RuntimeError("singular")
        e = xd - x
        w = np.linalg.solve(J, xd1 + alpha * e)
        # the model-free observer (24)-(25), implicit Sgn, written out in numpy (a baseline)
        qh, y = state[:2], state[2:]
        qt = q - qh
        qhd = y + P.Ko1 * qt + P.Kc * q
        acc = P.Ko2p1 * qt + P.Ko3 * np.clip(P.pred * qt / (P.dt2 * P.Ko3), -1.0, 1.0)
        state_next = np.concatenate([qh + dt * qhd + P.dt2 * acc, y + dt * (acc - P.Kc * w)])
        M = robot.mass(q)
        a = np.linalg.solve(J, xd2 + alpha * xd1 - robot.jacobian_dot(q, qhd) @ w)
        omega1 = M @ (a - alpha * qhd) + robot.coriolis(q, qhd) @ w + robot.Fd @ qhd
        omega1 = omega1 + robot.gravity(q)
        tau = omega1 + Kc * (w - qhd + alpha * (q - qh)) + J.T @ e
        es[k] = e
        if k == n_steps:
            break
        f = robot.forward_dynamics
        a1 = f(q, v, tau)
        a2 = f(q + 0.5 * dt * v, v + 0.5 * dt * a1, tau)
        a3 = f(q + 0.5 * dt * (v + 0.5 * dt * a1), v + 0.5 * dt * a2, tau)
        a4 = f(q + dt * (v + 0.5 * dt * a2), v + dt * a3, tau)
        q = q + dt / 6 * (v + 2 * (v + 0.5 * dt * a1) + 2 * (v + 0.5 * dt * a2) + (v + dt * a3))
        v = v + dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
        state = state_next
    return es, time.perf_counter() - t0


if __name__ == "__main__":
    from robotfb import simulate

    es, wall = plain_loop(5.0)
    ref = simulate({"simulation": {"duration": 5.0, "engine": "reference"}})
    print(
        f"plain loop 5 s: {wall:.2f} s, max |e - e_reference| over t < 0.6 s = "
        f"{np.abs(es[:600] - ref.e[:600]).max():.2e} m"
    )
