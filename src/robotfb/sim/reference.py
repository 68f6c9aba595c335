"""A reference solution of the *continuous-time* closed loop, for verification.

The paper's loop without sampling: plant (12), observer (24)-(25) and controller (37) all
evaluated continuously, the joint state ``[q, q', qh, y]`` integrated together by fixed-step RK4
with a small step ``h``. Used by the tests to check that the sampled loop of
:mod:`robotfb.sim.simulate` agrees with the continuous closed loop. It needs an observer with a
continuous right-hand side ``rhs(state, q, ctx)`` (the paper's model-free observer has one).
It is slow (plain numpy, four controller evaluations per step) and not meant for production runs.
"""

from __future__ import annotations

import math

import numpy as np

from robotfb.robots.base import Array
from robotfb.sim.build import Setup


def simulate_continuous(setup: Setup, h: float, duration: float) -> tuple[Array, Array, Array]:
    """Integrate the continuous closed loop with RK4 of step ``h`` (s) up to ``duration`` (s).

    Returns
    -------
    t, e, qt : ndarray
        Times (s), task errors (m, shape (m, n)) and observation errors (rad) at every step.
    """
    obs, ctrl, plant = setup.observer, setup.controller, setup.plant
    if not hasattr(obs, "rhs"):
        raise TypeError(f"observer {obs.name!r} has no continuous-time rhs")
    n = setup.n

    def f(t: float, z: Array) -> tuple[Array, Array]:
        q, v, o = z[:n], z[n : 2 * n], z[2 * n :]
        ctx = ctrl.context(t, q)
        qh_dot, y_dot = obs.rhs(o, q, ctx)
        tau = ctrl.torque(ctx, q, o[:n], qh_dot)
        dz = np.concatenate([v, plant.forward_dynamics(q, v, tau), qh_dot, y_dot])
        return dz, ctx.e

    steps = math.floor(duration / h + 1e-9)
    z = np.concatenate([setup.q0, setup.dq0, setup.qh0, setup.y0])
    t_out, e_out, qt_out = np.empty(steps + 1), np.empty((steps + 1, n)), np.empty((steps + 1, n))
    for k in range(steps + 1):
        t = k * h
        k1, e = f(t, z)
        t_out[k], e_out[k], qt_out[k] = t, e, z[:n] - z[2 * n : 3 * n]
        if k == steps:
            break
        k2, _ = f(t + h / 2, z + h / 2 * k1)
        k3, _ = f(t + h / 2, z + h / 2 * k2)
        k4, _ = f(t + h, z + h * k3)
        z = z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return t_out, e_out, qt_out
