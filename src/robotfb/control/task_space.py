"""The task-space tracking controller (37) with Omega1 of (32).

Only measured joint positions ``q`` and the observer's ``qh``, ``qh'`` enter the law::

    w      = J^{-1}(q) (xd' + alpha e)                                   from (28)
    Omega1 = M W_J(q, qh') (xd' + alpha e)
           + M J^{-1} (xd'' + alpha xd' - alpha J qh')
           + Vm(q, qh') w + Fd qh' + G(q)                                 (32)
    tau    = Omega1 + Kc (w - qh' + alpha qt) + J^T e                     (37)

with ``W_J(q, v) a = -J^{-1} Jdot(q, v) J^{-1} a``, the time derivative of J^{-1} along the
estimated joint velocity applied to ``xd' + alpha e`` (the form the derivation (30) produces;
see ``paper/EQUATIONS.md``). Combining the first two terms of Omega1::

    M J^{-1} (xd'' + alpha xd' - Jdot(q, qh') w) - alpha M qh'.

The law is written once, as the kernels :func:`task_context` and :func:`torque` over a robot
family's kernels (:data:`robotfb.kernels.Family`); the paper's controller block
(:class:`robotfb.control.paper.PaperController`) calls them (on the robot's compiled kernels,
or interpreted over the Python methods of a robot without any).
"""

from __future__ import annotations

from collections import namedtuple
from dataclasses import dataclass

import numpy as np

from robotfb.control.gains import Array
from robotfb.kernels import kernel

#: The controllers' scratch: ``J`` (m, n), ``x, e, b`` (m), ``w`` (n), ``jd, rhs`` (m), ``a``
#: (n), ``M`` (n, n), ``cw, fq`` (n); the null-space term's ``z`` (n), ``jz`` (m), ``pz`` (n),
#: ``L`` (n, n), ``Yt`` (m, n), ``A`` (m, m), ``y`` (n), ``s`` (m) and the self-motion
#: velocity ``nu`` (n) (:mod:`robotfb.control.base`) and a further ``v`` (n) for the baselines.
ControlWork = namedtuple("ControlWork", "J x e b w jd rhs a M cw fq z jz pz v L Yt A y s nu")


def control_work(n: int, m: int) -> ControlWork:
    """Scratch of the controller kernels for n joints and m task coordinates."""
    z = np.zeros
    return ControlWork(
        z((m, n)), z(m), z(m), z(m), z(n), z(m), z(m), z(n), z((n, n)), z(n), z(n), z(n), z(m),
        z(n), z(n), z((n, n)), z((m, n)), z((m, m)), z(n), z(m), z(n),
    )  # fmt: skip


@kernel(inline="always")
def task_context(fam, P, W, q, xd, xd1, alpha, max_cond, C, info):
    """The task quantities at the reading ``q`` into ``C``: x, e (23), J and ``w = J^{-1}(xd' +
    alpha e)`` (28). False when J is near singular (``sigma_min <= sigma_max / max_cond``;
    ``info[0:2]`` = cond(J), sigma_min) or exactly singular."""
    fam.prepare(P, W, q)
    fam.jacobian(P, W, C.J)
    if fam.near_singular(P, W, C.J, max_cond, info):
        return False
    fam.task(P, W, xd, C.x, C.e)
    for r in range(C.b.size):
        C.b[r] = xd1[r] + alpha * C.e[r]
    return fam.solve(P, W, C.J, C.b, C.w)  # (28)


@kernel(inline="always")
def torque(fam, P, W, alpha, Kc, xd1, xd2, q, qh, qhd, C, tau):
    """The torque (37) into ``tau`` from the context ``C`` of :func:`task_context` at ``q``,
    the estimates ``qh``, ``qhd``; False when J is exactly singular."""
    n = q.size
    fam.jdot_w(P, W, qhd, C.w, C.jd)
    for r in range(C.rhs.size):
        C.rhs[r] = xd2[r] + alpha * xd1[r] - C.jd[r]
    ok = fam.solve(P, W, C.J, C.rhs, C.a)  # J^{-1}(xd'' + alpha xd' - Jdot(q, qh') w)
    fam.mass(P, W, C.M)
    fam.bias(P, W, qhd, C.w, C.cw)  # Vm(q, qh') w + G
    fam.friction(P, qhd, C.fq)  # Fd qh'
    for i in range(n):
        u = 0.0
        for c in range(n):
            u += C.M[i, c] * (C.a[c] - alpha * qhd[c])
        jte = 0.0
        for r in range(C.e.size):
            jte += C.J[r, i] * C.e[r]
        om = u + C.cw[i] + C.fq[i]  # Omega1 (32)
        tau[i] = om + Kc[i] * (C.w[i] - qhd[i] + alpha * (q[i] - qh[i])) + jte  # (37)
    return ok


@dataclass(frozen=True, slots=True)
class TaskContext:
    """Task-space quantities at one sample, computed from the measured ``q`` only.

    Attributes
    ----------
    t : float
        Time, s.
    x, J : ndarray
        Task position (1), m, and Jacobian (3) at the measured q.
    xd, xd1, xd2 : ndarray
        Desired position, velocity and acceleration, m, m/s, m/s^2.
    e : ndarray
        Task error (23) ``xd - x``, m.
    w : ndarray
        ``J^{-1}(xd' + alpha e)``, rad/s: the desired joint velocity of (28); the paper's
        observer (25) uses it too.
    """

    t: float
    x: Array
    J: Array
    xd: Array
    xd1: Array
    xd2: Array
    e: Array
    w: Array
