"""The controller (37) at fixed numeric states, against the equations evaluated independently."""

import numpy as np
import pytest

from robotfb.context import BuildContext
from robotfb.control.gains import Gains
from robotfb.control.paper import PaperController
from robotfb.robots.planar2 import Planar2
from robotfb.trajectories.paper import PaperTrajectory

ROBOT = Planar2()
GAINS = Gains.create(2, alpha=1.0, Ko1=40.0, Ko3=5.0, Kc=[10.0, 7.0])
CTRL = PaperController(None, BuildContext(n=2, dt=1e-3, gains=GAINS, model=ROBOT))
CTRL.trajectory = PaperTrajectory()


def W_J_fd(q, v, h=1e-6):
    """d/dt J^{-1}(q) along v, by central differences of the inverse (independent of Jdot)."""
    Jinv = lambda p: np.linalg.inv(ROBOT.kinematics(p)[1])
    return (Jinv(q + h * v) - Jinv(q - h * v)) / (2 * h)


@pytest.mark.parametrize("seed", range(5))
def test_torque_equals_eq37(seed):
    rng = np.random.default_rng(seed)
    t = rng.uniform(0, 60)
    q = np.array([0.4, 0.4]) + rng.uniform(-0.3, 0.3, 2)
    qh = q + rng.uniform(-0.1, 0.1, 2)
    qh_dot = rng.uniform(-1, 1, 2)
    ctx = CTRL.context(t, q)
    tau = CTRL.torque(ctx, q, qh, qh_dot)

    # by hand: xd, derivatives of the documented trajectory; J, M, Vm, G, Fd of (60)-(63)
    a = 1.0
    xd = np.array([0.5 * np.cos(0.1 * t), 0.6 + 0.2 * np.sin(0.2 * t)])
    xd1 = np.array([-0.05 * np.sin(0.1 * t), 0.04 * np.cos(0.2 * t)])  # (64)
    xd2 = np.array([-0.005 * np.cos(0.1 * t), -0.008 * np.sin(0.2 * t)])
    l = 0.6
    x = np.array([l * np.cos(q[0]) + l * np.cos(q.sum()), l * np.sin(q[0]) + l * np.sin(q.sum())])
    e = xd - x  # (23)
    J = np.array(
        [
            [-l * np.sin(q[0]) - l * np.sin(q.sum()), -l * np.sin(q.sum())],
            [l * np.cos(q[0]) + l * np.cos(q.sum()), l * np.cos(q.sum())],
        ]
    )
    Jinv = np.linalg.inv(J)
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    M = np.array([[0.43 + 0.93 + 0.72 * c2, 0.43 + 0.36 * c2], [0.43 + 0.36 * c2, 0.43]])
    Vm = 0.36 * s2 * np.array([[-qh_dot[1], -(qh_dot[0] + qh_dot[1])], [qh_dot[0], 0]])
    G = np.array([22.344 * np.cos(q[0]) + 5.88 * np.cos(q.sum()), 5.88 * np.cos(q.sum())])
    Fd = np.eye(2)
    u = xd1 + a * e
    omega1 = (
        M @ W_J_fd(q, qh_dot) @ u
        + M @ Jinv @ (xd2 + a * xd1 - a * J @ qh_dot)
        + Vm @ Jinv @ u
        + Fd @ qh_dot
        + G
    )  # (32)
    Kc = np.diag([10.0, 7.0])
    expected = omega1 + Kc @ (Jinv @ u - qh_dot + a * (q - qh)) + J.T @ e  # (37)
    np.testing.assert_allclose(ctx.e, e, atol=1e-14)
    np.testing.assert_allclose(ctx.w, Jinv @ u, rtol=1e-12)
    np.testing.assert_allclose(tau, expected, rtol=1e-7, atol=1e-8)


def test_identity_38():
    """J^{-1}(xd' + alpha e) - qh' + alpha qt = r + s with r (28) and s (36) from the true q'."""
    q, dq = np.array([0.5, 0.6]), np.array([0.2, -0.1])
    qh, qt_dot = np.array([0.45, 0.62]), np.array([0.03, 0.01])
    qh_dot = dq - qt_dot
    ctx = CTRL.context(3.0, q)
    r = ctx.w - dq  # (28)
    s = qt_dot + 1.0 * (q - qh)  # (36)
    np.testing.assert_allclose(ctx.w - qh_dot + 1.0 * (q - qh), r + s, atol=1e-14)
