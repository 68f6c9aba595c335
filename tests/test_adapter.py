"""The adapter from robots to the kernel interface (robotfb.robots.adapter)."""

import numpy as np

from robotfb.robots.adapter import family_of
from robotfb.robots.base import RobotBase
from robotfb.robots.planar2 import KERNELS, Planar2


class PythonPlanar2(RobotBase):
    """A planar 2-link arm (l1 = l2 = 0.6 m) as a plugin without kernels: Python methods."""

    name, n = "py-planar2", 2

    def kinematics(self, q):
        c1, s1, c12, s12 = np.cos(q[0]), np.sin(q[0]), np.cos(q[0] + q[1]), np.sin(q[0] + q[1])
        x = np.array([0.6 * (c1 + c12), 0.6 * (s1 + s12)])
        return x, np.array([[-0.6 * (s1 + s12), -0.6 * s12], [0.6 * (c1 + c12), 0.6 * c12]])


def test_family_of_gives_the_kernels_or_the_python_family():
    fam, _, _, compiled = family_of(Planar2())
    assert compiled and fam is KERNELS
    pfam, robot, _, compiled = family_of(PythonPlanar2())
    assert not compiled and pfam is not KERNELS and isinstance(robot, PythonPlanar2)


def test_python_family_evaluates_the_robot_methods():
    """The adapted family against the planar2 closed forms written out here: x = (l1 c1 + l2
    c12, l1 s1 + l2 s12), its Jacobian, J^-1 b, and the singularity rule."""
    r = PythonPlanar2()
    fam, P, W, _ = family_of(r)
    q = np.array([0.3, 0.9])
    fam.prepare(P, W, q)
    x, e, J, w = np.zeros(2), np.zeros(2), np.zeros((2, 2)), np.zeros(2)
    xd = np.array([0.5, 0.7])
    fam.task(P, W, xd, x, e)
    fam.jacobian(P, W, J)
    c1, s1, c12, s12 = np.cos(0.3), np.sin(0.3), np.cos(1.2), np.sin(1.2)
    np.testing.assert_allclose(x, [0.6 * c1 + 0.6 * c12, 0.6 * s1 + 0.6 * s12], rtol=1e-14)
    np.testing.assert_allclose(e, xd - x, rtol=1e-14)
    Jref = np.array([[-0.6 * s1 - 0.6 * s12, -0.6 * s12], [0.6 * c1 + 0.6 * c12, 0.6 * c12]])
    np.testing.assert_allclose(J, Jref, rtol=1e-14)
    assert fam.solve(P, W, J, np.array([1.0, 2.0]), w)
    np.testing.assert_allclose(Jref @ w, [1.0, 2.0], rtol=1e-12)
    assert not fam.solve(P, W, np.zeros((2, 2)), np.ones(2), w)
    info = np.zeros(2)
    assert not fam.near_singular(P, W, J, 1e4, info)
    assert fam.near_singular(P, W, np.array([[1.0, 2.0], [2.0, 4.0]]), 1e4, info)
