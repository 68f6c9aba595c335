"""A reference solution of the *continuous-time* closed loop, for verification.

The paper's loop without sampling: plant (12), observer (24)-(25) and controller (37) all
evaluated continuously, the joint state ``[q, q', qh, y]`` integrated together by fixed-step RK4
with a small step ``h``. Used by the tests to check that the sampled loop of
:mod:`robotfb.sim.driver` agrees with the continuous closed loop. It needs an observer with a
continuous right-hand side kernel ``rhs(P, st, q, w, qhd, yd)`` (the paper's model-free observer
has one) and robots with kernels; it runs compiled, on the same controller and plant kernels as
the sampled loop (what it checks is the sampling, not the blocks).
"""

from __future__ import annotations

import math

import numpy as np

from robotfb.control.task_space import control_work, task_context, torque
from robotfb.kernels import kernel
from robotfb.robots.base import Array
from robotfb.sim.build import Setup, task_dim


@kernel(inline="always")
def _f(K, P, S, z, xd, xd1, xd2, dz, tau, info):
    """dz/dt of the continuous loop at ``z = [q, q', qh, y]``; False when J is singular."""
    famM, famP, rhs = K
    PM, PP, OP, alpha, Kc = P
    WM, WP, C, zero = S
    n = zero.size
    q, v, o = z[:n], z[n : 2 * n], z[2 * n :]
    if not task_context(famM, PM, WM, q, xd, xd1, alpha, np.inf, C, info):
        return False
    rhs(OP, o, q, C.w, dz[2 * n : 3 * n], dz[3 * n :])
    torque(famM, PM, WM, alpha, Kc, xd1, xd2, q, o[:n], dz[2 * n : 3 * n], C, tau)
    famP.base(PP, WP, q)
    ok = famP.accel(PP, WP, q, zero, v, tau, dz[n : 2 * n])
    for i in range(n):
        dz[i] = v[i]
    return ok


@kernel
def _integrate(K, P, S, z0, h, XD, XD1, XD2, e_out, qt_out, work, tau, info):
    """RK4 of step h; row 2k of XD.. is t = k h, row 2k + 1 is t = (k + 1/2) h."""
    n = S[3].size
    steps = e_out.shape[0] - 1
    z = work[0]
    k1, k2, k3, k4, zs = work[1], work[2], work[3], work[4], work[5]
    for i in range(z.size):
        z[i] = z0[i]
    for k in range(steps + 1):
        ok = _f(K, P, S, z, XD[2 * k], XD1[2 * k], XD2[2 * k], k1, tau, info)
        for r in range(e_out.shape[1]):
            e_out[k, r] = S[2].e[r]
        for i in range(n):
            qt_out[k, i] = z[i] - z[2 * n + i]
        if not ok or k == steps:
            return k
        for i in range(z.size):
            zs[i] = z[i] + h / 2 * k1[i]
        _f(K, P, S, zs, XD[2 * k + 1], XD1[2 * k + 1], XD2[2 * k + 1], k2, tau, info)
        for i in range(z.size):
            zs[i] = z[i] + h / 2 * k2[i]
        _f(K, P, S, zs, XD[2 * k + 1], XD1[2 * k + 1], XD2[2 * k + 1], k3, tau, info)
        for i in range(z.size):
            zs[i] = z[i] + h * k3[i]
        _f(K, P, S, zs, XD[2 * k + 2], XD1[2 * k + 2], XD2[2 * k + 2], k4, tau, info)
        for i in range(z.size):
            z[i] = z[i] + h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i])
    return steps


def simulate_continuous(setup: Setup, h: float, duration: float) -> tuple[Array, Array, Array]:
    """Integrate the continuous closed loop with RK4 of step ``h`` (s) up to ``duration`` (s).

    Returns
    -------
    t, e, qt : ndarray
        Times (s), task errors (m, shape (m, n)) and observation errors (rad) at every step.

    Raises
    ------
    TypeError
        When the observer has no continuous right-hand side kernel.
    """
    from robotfb.sim.engine import _family

    obs, n = setup.blocks.observer, setup.n
    rhs = type(obs).rhs_kernel
    if rhs is None:
        raise TypeError(f"observer {obs.name!r} has no continuous-time rhs")
    steps = math.floor(duration / h + 1e-9)
    ts = np.arange(2 * steps + 1) * (h / 2)
    XD, XD1, XD2 = (np.ascontiguousarray(a.T) for a in setup.blocks.trajectory.derivatives(ts, 2))
    famM, PM, WM = _family(setup.blocks.model)
    famP, PP, WP = _family(setup.blocks.plant)
    mt = task_dim(setup.blocks.model)
    K = (famM, famP, rhs)
    P = (
        PM,
        PP,
        obs.params,
        float(setup.blocks.gains.alpha),
        np.asarray(setup.blocks.gains.Kc, float),
    )
    S = (WM, WP, control_work(n, mt), np.zeros(n))
    z0 = np.concatenate(
        [setup.initial.q0, setup.initial.dq0, setup.initial.qh0, setup.initial.y0]
    ).astype(float)
    e_out, qt_out = np.zeros((steps + 1, mt)), np.zeros((steps + 1, n))
    work = np.zeros((6, z0.size))
    last = _integrate(K, P, S, z0, h, XD, XD1, XD2, e_out, qt_out, work, np.zeros(n),
                      np.zeros(2))  # fmt: skip
    t = np.arange(steps + 1) * h
    return t[: last + 1], e_out[: last + 1], qt_out[: last + 1]
