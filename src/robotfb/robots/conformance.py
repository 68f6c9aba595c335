"""Conformance checks any Robot plugin should pass (used by robotfb's tests on every registered
robot; plugin authors can call :func:`check_robot` in their own tests).

Each check compares the model against an independent computation: central finite differences
of the kinematics, of J and of M, and the dynamics equation (12) itself.
"""

from __future__ import annotations

import numpy as np

from robotfb.kernels import has_kernels
from robotfb.robots.base import Array, Robot


def _fd(fun, q: Array, d: Array, h: float = 1e-6) -> Array:
    return (fun(q + h * d) - fun(q - h * d)) / (2 * h)


def _fd_task(robot: Robot, q: Array, d: Array, h: float = 1e-6) -> Array:
    """Task velocity along d by central differences of the task error (orientation tasks: the
    log map of the relative rotation, i.e. the angular velocity)."""
    return robot.task_error(robot.kinematics(q + h * d)[0], robot.kinematics(q - h * d)[0]) / (
        2 * h
    )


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
    out = {
        "jacobian": float(np.abs(J - J_fd).max()),
        "jacobian_dot": float(np.abs(robot.jacobian_dot(q, v) - Jdot_fd).max()),
        "mass_symmetry": float(np.abs(M - M.T).max()),
        "mass_min_eig": float(np.linalg.eigvalsh(0.5 * (M + M.T)).min()),
        "property4": float(p4),
        "forward_dynamics": float(np.abs(resid).max()),
    }
    if has_kernels(robot):
        out.update(check_kernels(robot, q, v))
    return out


def check_kernels(robot: Robot, q: Array, v: Array) -> dict[str, float]:
    """Largest differences between a robot's family kernels (:data:`robotfb.kernels.Family`)
    and its Python methods at ``(q, v)``: ``kernel_x``, ``kernel_J``, ``kernel_jdot_w``,
    ``kernel_M``, ``kernel_bias`` (Vm w + G), ``kernel_friction``, ``kernel_accel`` (at
    ``q + dq`` from the base q), and ``kernel_solve`` (residual of J out = b)."""
    rng = np.random.default_rng(1)
    fam, P, W = robot.kernels, robot.params, robot.work()  # type: ignore[attr-defined]
    n = robot.n
    x_ref, J_ref = robot.kinematics(q)
    m = J_ref.shape[0]
    f = lambda a: np.ascontiguousarray(a, dtype=float)
    q, v = f(q), f(v)
    w, tau, dq = rng.standard_normal(n), rng.standard_normal(n) * 10, rng.uniform(-1e-3, 1e-3, n)
    fam.prepare(P, W, q)
    x, e, J, M = np.zeros(m), np.zeros(m), np.zeros((m, n)), np.zeros((n, n))
    fam.task(P, W, f(x_ref), x, e)
    fam.jacobian(P, W, J)
    fam.mass(P, W, M)
    jw, bias, fr = np.zeros(m), np.zeros(n), np.zeros(n)
    fam.jdot_w(P, W, v, w, jw)
    fam.bias(P, W, v, w, bias)
    fam.friction(P, v, fr)
    b, sol = rng.standard_normal(m), np.zeros(n)
    assert fam.solve(P, W, J, b.copy(), sol), "solve failed at a regular configuration"
    fam.base(P, W, q)
    acc = np.zeros(n)
    ok = fam.accel(P, W, q, dq, v, tau, acc)
    acc_ref = robot.forward_dynamics(q + dq, v, tau)
    scale = lambda a: max(1.0, float(np.abs(a).max()))
    return {
        "kernel_x": float(np.abs(e).max()),  # e = f(q) - x(q): zero when x is f(q)
        "kernel_J": float(np.abs(J - J_ref).max()),
        "kernel_jdot_w": float(np.abs(jw - robot.jacobian_dot(q, v) @ w).max()),
        "kernel_M": float(np.abs(M - robot.mass(q)).max()),
        "kernel_bias": float(np.abs(bias - robot.coriolis(q, v) @ w - robot.gravity(q)).max()),
        "kernel_friction": float(np.abs(fr - robot.Fd @ v).max()),
        "kernel_accel": float(np.abs(acc - acc_ref).max() / scale(acc_ref)) if ok else np.inf,
        "kernel_solve": float(np.abs(J @ sol - b).max()) if m == n else 0.0,
    }
