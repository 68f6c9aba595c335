"""Conformance checks any Robot plugin should pass (used by robotfb's tests on every registered
robot; plugin authors can call :func:`check_robot` in their own tests).

Each check compares the model against an independent computation: central finite differences
of the kinematics, of J and of M, and the dynamics equation (12) itself.
"""

from __future__ import annotations

import numpy as np

from robotfb.robots.base import Array, Robot


def _fd(fun, q: Array, d: Array, h: float = 1e-6) -> Array:
    return (fun(q + h * d) - fun(q - h * d)) / (2 * h)


def _fd_task(robot: Robot, q: Array, d: Array, h: float = 1e-6) -> Array:
    """Task velocity along d by central differences of the task error (orientation tasks: the
    log map of the relative rotation, i.e. the angular velocity)."""
    err = getattr(robot, "task_error", lambda a, b: a - b)
    return err(robot.kinematics(q + h * d)[0], robot.kinematics(q - h * d)[0]) / (2 * h)


def check_robot(robot: Robot, q: Array, v: Array) -> dict[str, float]:
    """Largest errors of one robot at one state ``(q, v)``.

    Returns
    -------
    dict
        ``jacobian`` (J vs finite differences of f), ``jacobian_dot`` (Jdot vs finite
        differences of J along v), ``mass_symmetry``, ``mass_min_eig`` (smallest eigenvalue of
        M, must be > 0), ``property4`` (|a^T (M' - 2 Vm) a| over random a, M' by finite
        differences along v), ``forward_dynamics`` (residual of (12) at the computed q'').
    """
    rng = np.random.default_rng(0)
    n = robot.n
    _, J = robot.kinematics(q)
    J_fd = np.column_stack([_fd_task(robot, q, np.eye(n)[i]) for i in range(n)])
    Jdot_fd = _fd(lambda p: robot.kinematics(p)[1], q, v)
    M = robot.mass(q)
    Mdot = _fd(robot.mass, q, v)
    S = Mdot - 2 * robot.coriolis(q, v)
    p4 = max(abs(a @ S @ a) for a in rng.standard_normal((5, n)))
    tau = rng.standard_normal(n) * 10
    qdd = robot.forward_dynamics(q, v, tau)
    resid = M @ qdd + robot.coriolis(q, v) @ v + robot.gravity(q) + robot.Fd @ v - tau
    return {
        "jacobian": float(np.abs(J - J_fd).max()),
        "jacobian_dot": float(np.abs(robot.jacobian_dot(q, v) - Jdot_fd).max()),
        "mass_symmetry": float(np.abs(M - M.T).max()),
        "mass_min_eig": float(np.linalg.eigvalsh(0.5 * (M + M.T)).min()),
        "property4": float(p4),
        "forward_dynamics": float(np.abs(resid).max()),
    }
