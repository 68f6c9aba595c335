"""The desired joint motion qd = h(xd) (Assumption 2) and its derivatives.

``qd`` comes from inverse kinematics along ``xd`` (continued from the previous point, starting on
the branch of the initial configuration); the derivatives from the differential kinematics::

    qd'   = J^{-1} xd'
    qd''  = J^{-1} (xd'' - Jdot(qd, qd') qd')
    qd''' = J^{-1} (xd''' - 2 Jdot(qd, qd') qd'' - Jdot(qd, qd'') qd' - D qd'),
            D = d/de Jdot(qd + e qd', qd') at e = 0 (central difference, step 1e-6)

With the controller (37) and the dynamics, N of (41)-(42) at z = 0 is ``Nd(t) = qd''(t)``
(``paper/EQUATIONS.md``), so the bounds of (43) are ``zeta_N1 = max |qd''|`` and
``zeta_N2 = max |qd'''|``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robotfb.robots.base import Array, Robot
from robotfb.trajectories.base import Trajectory


@dataclass(frozen=True)
class DesiredMotion:
    """Desired joint motion sampled on a time grid; arrays have shape (m, n)."""

    t: Array
    qd: Array
    qd1: Array
    qd2: Array
    qd3: Array

    def at(self, t: float) -> tuple[Array, Array, Array]:
        """``(qd, qd', qd'')`` at the grid point nearest to ``t``."""
        i = int(np.argmin(np.abs(self.t - t)))
        return self.qd[i], self.qd1[i], self.qd2[i]


def joint_derivatives(
    robot: Robot, q: Array, xd1: Array, xd2: Array, xd3: Array, h: float = 1e-6
) -> tuple[Array, Array, Array]:
    """``(qd', qd'', qd''')`` at joint position ``q`` for task derivatives ``xd', xd'', xd'''``."""
    _, J = robot.kinematics(q)
    solve = robot.task_solve
    v = solve(J, xd1)
    Jd = robot.jacobian_dot(q, v)
    a = solve(J, xd2 - Jd @ v)
    D = (robot.jacobian_dot(q + h * v, v) - robot.jacobian_dot(q - h * v, v)) / (2 * h)
    j = solve(J, xd3 - 2 * Jd @ a - robot.jacobian_dot(q, a) @ v - D @ v)
    return v, a, j


def desired_motion(
    robot: Robot, trajectory: Trajectory, q_start: Array, duration: float, step: float = 0.01
) -> DesiredMotion:
    """Inverse kinematics and derivatives of ``xd`` on ``[0, duration]`` every ``step`` s.

    Raises
    ------
    ValueError
        When a point of the path is out of reach or the inverse kinematics fails.
    """
    ts = np.linspace(0.0, duration, max(round(duration / step), 1) + 1)
    xd, xd1, xd2, xd3 = trajectory.derivatives(ts, 3)
    m, n = ts.size, robot.n
    out = {k: np.empty((m, n)) for k in ("qd", "qd1", "qd2", "qd3")}
    guess = np.asarray(q_start, float)
    ik = robot.inverse_kinematics
    for i in range(m):
        try:
            q = ik(xd[:, i], guess)
        except (ValueError, RuntimeError) as exc:
            raise ValueError(f"desired path at t = {ts[i]:.4g} s: {exc}") from None
        out["qd"][i] = q
        out["qd1"][i], out["qd2"][i], out["qd3"][i] = joint_derivatives(
            robot, q, xd1[:, i], xd2[:, i], xd3[:, i]
        )
        guess = q
    return DesiredMotion(ts, **out)
