"""The one adapter from a robot to the kernel interface (:data:`robotfb.kernels.Family`):
:func:`family_of` gives a robot's compiled kernels, record and scratch, or, for a robot without
kernels (a plugin written in Python), :func:`python_family`: the same kernel set over its Python
methods, interpreted. The generic Python loop of :mod:`robotfb.sim.driver` runs such a robot
through it (about 100x slower than the compiled driver). The other direction, Python methods
from kernels, is :class:`robotfb.robots.kernel_methods.KernelMethods`."""

from __future__ import annotations

from typing import Any

import numpy as np

from robotfb.kernels import Family, has_kernels
from robotfb.robots.base import Array
from robotfb.robots.linalg import singularity


class PyWork:
    """Scratch of the adapter: the prepared configuration and its kinematics."""

    q: Array
    x: Array
    J: Array


def family_of(robot: Any) -> tuple[Family, Any, Any, bool]:
    """``(family, P, W, compiled)`` of ``robot``: its kernels, parameter record and a fresh
    scratch (``compiled`` True), or :func:`python_family` when it has none."""
    if has_kernels(robot):
        return robot.kernels, robot.params, robot.work(), True
    return (*python_family(robot), False)


def python_family(robot: Any) -> tuple[Family, Any, PyWork]:
    """``(family, P, W)`` for ``robot``: P is the robot itself."""
    err, solve_ = robot.task_error, robot.task_solve

    def prepare(P: Any, W: PyWork, q: Array) -> None:
        W.q = np.array(q, dtype=float)
        W.x, W.J = P.kinematics(W.q)

    def task(P: Any, W: PyWork, xd: Array, x: Array, e: Array) -> None:
        x[:] = W.x
        e[:] = err(xd, W.x)

    def jacobian(P: Any, W: PyWork, J: Array) -> None:
        J[:] = W.J

    def near_singular(P: Any, W: PyWork, J: Array, max_cond: float, info: Array) -> bool:
        hit = singularity(J, max_cond)
        if hit is not None:
            info[0], info[1] = hit
        return hit is not None

    def solve(P: Any, W: PyWork, J: Array, b: Array, out: Array) -> bool:
        try:
            out[:] = solve_(J, b)
        except np.linalg.LinAlgError:
            return False
        return True

    def jdot_w(P: Any, W: PyWork, v: Array, w: Array, out: Array) -> None:
        out[:] = P.jacobian_dot(W.q, v) @ w

    def mass(P: Any, W: PyWork, M: Array) -> None:
        M[:] = P.mass(W.q)

    def bias(P: Any, W: PyWork, v: Array, w: Array, out: Array) -> None:
        out[:] = P.coriolis(W.q, v) @ w + P.gravity(W.q)

    def friction(P: Any, v: Array, out: Array) -> None:
        out[:] = P.Fd @ v

    def base(P: Any, W: PyWork, q: Array) -> None:
        pass

    def accel(P: Any, W: PyWork, q: Array, dq: Array, v: Array, tau: Array, qdd: Array) -> bool:
        try:
            qdd[:] = P.forward_dynamics(q + dq, v, tau)
        except np.linalg.LinAlgError:
            return False
        return True

    fam = Family(
        prepare, task, jacobian, near_singular, solve, jdot_w, mass, bias, friction, base, accel
    )
    return fam, robot, PyWork()
