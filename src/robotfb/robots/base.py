"""The Robot protocol: what the controller, the observer analysis and the plant need.

Conventions (SI units throughout): joint positions ``q`` in rad, velocities in rad/s, torques in
N m; task coordinates ``x`` in m (planar and position tasks). ``n`` is both the number of joints
and of task coordinates (the paper assumes a square Jacobian, Assumption 1).
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


@runtime_checkable
class Robot(Protocol):
    """A manipulator model: forward kinematics (1), Jacobian (3) and dynamics (12).

    Implementations are immutable: no method keeps state between calls.
    """

    name: str
    n: int
    Fd: Array  # (n, n) viscous friction matrix of (12), N m s/rad

    def kinematics(self, q: Array) -> tuple[Array, Array]:
        """Task position ``x = f(q)`` (1) in m and Jacobian ``J = df/dq`` (3) in m/rad."""
        ...

    def jacobian_dot(self, q: Array, v: Array) -> Array:
        """``Jdot(q, v) = sum_k dJ/dq_k v_k``: the time derivative of J along ``v`` (m/rad/s)."""
        ...

    def mass(self, q: Array) -> Array:
        """Inertia matrix ``M(q)`` of (12), kg m^2."""
        ...

    def coriolis(self, q: Array, v: Array) -> Array:
        """Centripetal-Coriolis matrix ``Vm(q, v)`` of (12) (Christoffel form, Property 4)."""
        ...

    def gravity(self, q: Array) -> Array:
        """Gravity torque ``G(q)`` of (12), N m."""
        ...

    def forward_dynamics(self, q: Array, v: Array, tau: Array) -> Array:
        """Joint acceleration from (12): ``M^{-1} (tau - Vm v - G - Fd v)``, rad/s^2."""
        ...

    def default_q0(self) -> Array:
        """A documented, non-singular initial configuration, rad."""
        ...

    def describe(self) -> dict[str, Any]:
        """Parameters shown in a run's settings table (plain JSON-able values)."""
        ...


class RobotBase:
    """Shared generic implementations for robots that only define the model terms, and the
    optional features a robot may have (declared here with their defaults).

    A robot class is constructed as ``cls(options, context)`` (a
    :class:`~robotfb.context.BuildContext`, which robots may ignore).
    """

    name: str = "robot"
    n: int = 0
    Fd: Array
    #: the pydantic model of the robot's options (None: a plain dict of options)
    Options: Any = None
    #: the validated options the robot was built with
    options: Any = None
    #: number of task coordinates when it differs from ``n`` (0: as many as joints)
    m: int = 0
    #: compiled kernels (:class:`robotfb.kernels.RobotKernels`) over the ``params`` record, or
    #: None for a robot with Python methods only
    kernels: Any = None
    params: Any = None
    #: (lower, upper) joint position limits, rad, or None
    position_limits: tuple[Array, Array] | None = None
    #: actuator effort limits, N m (inf: none), or None for a robot without them
    effort_limit: Array | None = None
    #: robotfb chooses Kc and the plant substeps from the model (robotfb.robots.defaults)
    auto_defaults: bool = False

    def forward_dynamics(self, q: Array, v: Array, tau: Array) -> Array:
        """Joint acceleration from (12) by a dense solve, rad/s^2."""
        M = self.mass(q)  # type: ignore[attr-defined]
        h = self.coriolis(q, v) @ v + self.gravity(q) + self.Fd @ v  # type: ignore[attr-defined]
        return np.linalg.solve(M, tau - h)

    def task_error(self, xd: Array, x: Array) -> Array:
        """Task error (23) ``e = xd - x`` (robots with orientation tasks override this)."""
        return xd - x

    def task_solve(self, J: Array, b: Array) -> Array:
        """``J^{-1} b`` (robots with a non-square J override this with a pseudo-inverse)."""
        return np.linalg.solve(J, b)

    def inverse_kinematics(
        self, x: Array, q_guess: Array, *, tol: float = 1e-12, max_iter: int = 200
    ) -> Array:
        """Joint position with ``task_error(x, f(q)) = 0`` by Newton iterations from ``q_guess``.

        For a redundant robot the minimum-norm step keeps the solution near ``q_guess``.

        Raises
        ------
        RuntimeError
            When the iteration does not reach ``tol`` in ``max_iter`` steps.
        """
        q = np.array(q_guess, dtype=float)
        err = np.full(len(x), np.inf)
        for _ in range(max_iter):
            xq, J = self.kinematics(q)  # type: ignore[attr-defined]
            err = self.task_error(x, xq)
            if np.linalg.norm(err) < tol:
                return q
            lam = 1e-10
            step = J.T @ np.linalg.solve(J @ J.T + lam * np.eye(len(err)), err)
            scale = min(1.0, 0.5 / max(np.abs(step).max(), 1e-300))  # at most 0.5 rad a step
            q = q + scale * step
        raise RuntimeError(
            f"inverse kinematics did not converge (|x - f(q)| = {np.linalg.norm(err):.3g} m)"
        )
