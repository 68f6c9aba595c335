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
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robotfb.control.gains import Array, Gains
from robotfb.robots.base import Robot
from robotfb.trajectories.base import Trajectory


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
    tau_prev : ndarray or None
        The torque applied over the previous sample, N m (for model-based observer terms).
    true_dq : ndarray or None
        The plant's true joint velocity, rad/s: known only to the simulator, read only by the
        ``exact`` reference observer.
    """

    t: float
    x: Array
    J: Array
    xd: Array
    xd1: Array
    xd2: Array
    e: Array
    w: Array
    tau_prev: Array | None = None
    true_dq: Array | None = None


class TaskSpaceController:
    """Model-based task-space tracking controller (37).

    Parameters
    ----------
    model : Robot
        The model the controller uses (may differ from the simulated plant).
    trajectory : Trajectory
        Desired task motion.
    gains : Gains
        alpha and Kc are used here; Ko* belong to the observer.
    """

    def __init__(self, model: Robot, trajectory: Trajectory, gains: Gains) -> None:
        m = int(getattr(model, "m", model.n))
        if trajectory.n != m:
            raise ValueError(
                f"trajectory {trajectory.name!r} has {trajectory.n} task coordinates, "
                f"robot {model.name!r} has {m}"
            )
        self.model = model
        self.trajectory = trajectory
        self.gains = gains
        # e = xd - x and J^{-1} b, unless the robot defines an orientation error or a
        # pseudo-inverse (URDF pose tasks, redundant arms)
        self.task_error = getattr(model, "task_error", _difference)
        self.task_solve = getattr(model, "task_solve", np.linalg.solve)

    def context(
        self,
        t: float,
        q: Array,
        tau_prev: Array | None = None,
        true_dq: Array | None = None,
        reference: tuple[Array, Array, Array] | None = None,
    ) -> TaskContext:
        """Task-space quantities at time ``t`` (s) and measured joints ``q`` (rad).

        ``reference`` is ``(xd, xd', xd'')`` at ``t`` when already evaluated (the simulation
        loop evaluates the trajectory on the whole sample grid at once).
        """
        xd, xd1, xd2 = self.trajectory.derivatives(t, 2) if reference is None else reference
        x, J = self.model.kinematics(q)
        e = self.task_error(xd, x)  # (23)
        w = self.task_solve(J, xd1 + self.gains.alpha * e)  # J^{-1}(xd' + alpha e), (28)
        return TaskContext(t, x, J, xd, xd1, xd2, e, w, tau_prev, true_dq)

    def torque(self, ctx: TaskContext, q: Array, qh: Array, qh_dot: Array) -> Array:
        """Control torque (37), N m, from measured ``q``, observed ``qh`` and ``qh'``."""
        m = self.model
        alpha, Kc = self.gains.alpha, self.gains.Kc
        M = m.mass(q)
        Jdot_h = m.jacobian_dot(q, qh_dot)
        # (32): M J^{-1}(xd'' + alpha xd' - Jdot(q, qh') w) - alpha M qh'
        #       + Vm(q, qh') w + Fd qh' + G
        a = self.task_solve(ctx.J, ctx.xd2 + alpha * ctx.xd1 - Jdot_h @ ctx.w)
        omega1 = (
            M @ (a - alpha * qh_dot) + m.coriolis(q, qh_dot) @ ctx.w + m.Fd @ qh_dot + m.gravity(q)
        )
        qt = q - qh  # (26)
        return omega1 + Kc * (ctx.w - qh_dot + alpha * qt) + ctx.J.T @ ctx.e  # (37)


def _difference(xd: Array, x: Array) -> Array:
    return xd - x
