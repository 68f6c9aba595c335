"""planar2 against independent computations: finite differences, Property 4, (12), closed forms."""

import math

import numpy as np
import pytest

from robotfb.robots.conformance import check_robot
from robotfb.robots.planar2 import Planar2


@pytest.fixture
def robot():
    return Planar2()


def random_states(k=20, seed=1):
    rng = np.random.default_rng(seed)
    return [(rng.uniform(-3, 3, 2), rng.uniform(-2, 2, 2)) for _ in range(k)]


@pytest.mark.parametrize("q, v", random_states())
def test_conformance(robot, q, v):
    r = check_robot(robot, q, v)
    assert r["jacobian"] < 1e-8
    assert r["jacobian_dot"] < 1e-7
    assert r["mass_symmetry"] == 0.0
    assert r["mass_min_eig"] > 0.05
    assert r["property4"] < 1e-7
    assert r["forward_dynamics"] < 1e-10


def test_printed_pair_violates_property4():
    """The paper's printed M (with s2) and Vm (opposite sign) fail Property 4: why we corrected."""
    p1 = 0.36
    q, v = np.array([0.3, 0.7]), np.array([0.5, -1.2])
    s2, c2 = math.sin(q[1]), math.cos(q[1])
    # printed M = [[p2+p3+2p1 s2, p2+p1 s2],[p2+p1 s2, p2]] -> dM/dt = p1 c2 q2' [[2,1],[1,0]]
    Mdot = p1 * c2 * v[1] * np.array([[2, 1], [1, 0]])
    Vm = np.array([[p1 * s2 * v[1], p1 * s2 * (v[0] + v[1])], [-p1 * s2 * v[0], 0]])
    a = np.array([1.0, 0.3])
    assert abs(a @ (Mdot - 2 * Vm) @ a) > 0.1


def test_mass_closed_form(robot):
    q = np.array([0.2, 1.1])
    c2 = math.cos(1.1)
    M = robot.mass(q)
    assert M[0, 0] == pytest.approx(0.43 + 0.93 + 2 * 0.36 * c2)
    assert M[0, 1] == pytest.approx(0.43 + 0.36 * c2)
    assert M[1, 1] == pytest.approx(0.43)


def test_l1_follows_from_parameters(robot):
    # p1 = m2 l1 lc2, p5 = m2 lc2 g  =>  l1 = p1 g / p5 (g = 9.8)
    assert 0.36 * 9.8 / 5.88 == pytest.approx(robot.l1, abs=1e-12)


def test_gravity_matches_potential_energy(robot):
    # G = dU/dq with U = p4/g*g*s1... : check G against finite differences of the potential
    # U(q) = p4 sin q1 + p5 sin(q1 + q2) (heights times weights; p4, p5 already include g)
    U = lambda q: 22.344 * math.sin(q[0]) + 5.88 * math.sin(q[0] + q[1])
    q = np.array([0.7, -0.4])
    h = 1e-6
    grad = [(U(q + h * e) - U(q - h * e)) / (2 * h) for e in np.eye(2)]
    np.testing.assert_allclose(robot.gravity(q), grad, rtol=1e-8)


def test_forward_kinematics_closed_form(robot):
    x, _ = robot.kinematics(np.array([0.4, 0.4]))
    np.testing.assert_allclose(
        x, [0.6 * (math.cos(0.4) + math.cos(0.8)), 0.6 * (math.sin(0.4) + math.sin(0.8))]
    )


@pytest.mark.parametrize("q", [np.array([0.4, 0.4]), np.array([-1.0, 2.0]), np.array([2.0, -0.5])])
def test_inverse_kinematics_round_trip(robot, q):
    x, _ = robot.kinematics(q)
    np.testing.assert_allclose(robot.inverse_kinematics(x, q), q, atol=1e-12)
    # the generic Newton IK of the base class agrees
    from robotfb.robots.base import RobotBase

    np.testing.assert_allclose(RobotBase.inverse_kinematics(robot, x, q + 0.05), q, atol=1e-9)


def test_inverse_kinematics_out_of_reach(robot):
    with pytest.raises(ValueError, match="out of reach"):
        robot.inverse_kinematics(np.array([1.3, 0.0]), np.array([0.1, 0.1]))


def test_forward_dynamics_against_generic_solve(robot):
    from robotfb.robots.base import RobotBase

    q, v, tau = np.array([0.3, 0.9]), np.array([1.0, -2.0]), np.array([3.0, -1.0])
    np.testing.assert_allclose(
        robot.forward_dynamics(q, v, tau), RobotBase.forward_dynamics(robot, q, v, tau), rtol=1e-12
    )


def test_energy_balance(robot):
    """Kinetic + potential energy change equals the work of tau minus friction losses (the RK4
    kernel over the planar2 family kernels)."""
    from robotfb.sim.integrators import integrator_work, rk4

    fam, P, W, S = robot.kernels, robot.params, robot.work(), integrator_work(2)

    U = lambda q: 22.344 * math.sin(q[0]) + 5.88 * math.sin(q[0] + q[1])
    E = lambda q, v: 0.5 * v @ robot.mass(q) @ v + U(q)
    q, v = np.array([0.4, 0.4]), np.array([0.5, -0.5])
    tau = np.array([1.0, 0.5])
    h, work = 1e-4, 0.0
    e0 = E(q, v)
    for _ in range(5000):
        p0 = (tau - robot.Fd @ v) @ v
        q1, v1 = q.copy(), v.copy()
        assert rk4(fam, P, W, q1, v1, tau, h, S)
        p1 = (tau - robot.Fd @ v1) @ v1
        work += 0.5 * h * (p0 + p1)  # trapezoid of the power
        q, v = q1, v1
    assert E(q, v) - e0 == pytest.approx(work, rel=1e-5, abs=1e-6)


def test_rk4_stage_rotation_equals_libm():
    """The planar2 RK4 stages rotate the sample's sin/cos by their offsets: within 2.5e-16 of
    libm at ``a + d`` for the polynomial range |d| <= 0.01, and libm itself beyond it."""
    from robotfb.robots.planar2 import _rotate

    rng = np.random.default_rng(3)
    worst = 0.0
    for _ in range(2000):
        a = rng.uniform(-10, 10)
        for d in (rng.uniform(-0.01, 0.01), rng.uniform(-1e-6, 1e-6), 0.0, 0.01, -0.01):
            d = (a + d) - a  # an offset with a + d exact, so libm's argument is the true angle
            c, s = _rotate(a, math.cos(a), math.sin(a), d)
            worst = max(worst, abs(c - math.cos(a + d)), abs(s - math.sin(a + d)))
    assert worst < 2.5e-16
    a, d = 0.7, 0.3
    assert _rotate(a, math.cos(a), math.sin(a), d) == (math.cos(a + d), math.sin(a + d))


def _closed_forms(q, v):
    """planar2 written out here from (1), (3), (60)-(63) (corrected) and the default
    parameters, independently of the robot's code: x, J, Jdot, M, Vm, G, Fd."""
    l1 = l2 = 0.6
    p1, p2, p3, p4, p5, p6, p7 = 0.36, 0.43, 0.93, 22.344, 5.88, 1.0, 1.0
    c1, s1, c2, s2 = math.cos(q[0]), math.sin(q[0]), math.cos(q[1]), math.sin(q[1])
    c12, s12 = math.cos(q[0] + q[1]), math.sin(q[0] + q[1])
    x = np.array([l1 * c1 + l2 * c12, l1 * s1 + l2 * s12])
    J = np.array([[-l1 * s1 - l2 * s12, -l2 * s12], [l1 * c1 + l2 * c12, l2 * c12]])
    w1, w12 = v[0], v[0] + v[1]
    Jd = np.array(
        [
            [-l1 * c1 * w1 - l2 * c12 * w12, -l2 * c12 * w12],
            [-l1 * s1 * w1 - l2 * s12 * w12, -l2 * s12 * w12],
        ]
    )
    M = np.array([[p2 + p3 + 2 * p1 * c2, p2 + p1 * c2], [p2 + p1 * c2, p2]])
    Vm = p1 * s2 * np.array([[-v[1], -(v[0] + v[1])], [v[0], 0.0]])
    G = np.array([p4 * c1 + p5 * c12, p5 * c12])
    return x, J, Jd, M, Vm, G, np.diag([p6, p7])


def test_family_kernels_equal_the_closed_forms(robot):
    """The planar2 family kernels against the model written out in this test (not the robot's
    Python methods, which call the same kernels), the forward dynamics against numpy's solve
    of (12), at random states."""
    from robotfb.robots import planar2 as p2

    rng = np.random.default_rng(7)
    fam, P, W = robot.kernels, robot.params, robot.work()
    for _ in range(20):
        q, v, w, tau = (rng.uniform(-2, 2, 2) for _ in range(4))
        dq = rng.uniform(-0.01, 0.01, 2)
        xr, Jr, Jdr, Mr, Vm, G, Fd = _closed_forms(q, v)
        fam.prepare(P, W, q)
        x, e, J, M = np.zeros(2), np.zeros(2), np.zeros((2, 2)), np.zeros((2, 2))
        fam.task(P, W, np.zeros(2), x, e)
        fam.jacobian(P, W, J)
        fam.mass(P, W, M)
        np.testing.assert_allclose(x, xr, atol=1e-15)
        np.testing.assert_allclose(e, -xr, atol=1e-15)
        np.testing.assert_allclose(J, Jr, atol=1e-15)
        np.testing.assert_allclose(M, Mr, atol=1e-15)
        out = np.zeros(2)
        fam.jdot_w(P, W, v, w, out)
        np.testing.assert_allclose(out, Jdr @ w, atol=1e-14)
        fam.bias(P, W, v, w, out)
        np.testing.assert_allclose(out, Vm @ w + G, atol=1e-13)
        fam.friction(P, v, out)
        np.testing.assert_allclose(out, Fd @ v, atol=1e-15)
        assert fam.accel(P, W, q, dq, v, tau, out)
        _, _, _, Mq, Vq, Gq, _ = _closed_forms(q + dq, v)
        ref = np.linalg.solve(Mq, tau - Vq @ v - Gq - Fd @ v)
        np.testing.assert_allclose(out, ref, rtol=1e-12, atol=1e-12)
        assert p2.solve(P, W, J, tau.copy(), out)
        np.testing.assert_allclose(J @ out, tau, rtol=1e-12)
