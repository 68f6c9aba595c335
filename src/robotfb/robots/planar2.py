"""The paper's planar 2-link manipulator, Section V, (60)-(63), with the corrected M and Vm.

The printed (60) has ``s2`` where ``c2`` belongs and (61) the opposite sign; the printed pair
violates Property 4. This module implements the standard model (see ``paper/EQUATIONS.md``)::

    M  = [[p2 + p3 + 2 p1 c2,  p2 + p1 c2], [p2 + p1 c2,  p2]]          (60, corrected)
    Vm = p1 s2 [[-q2',  -(q1' + q2')], [q1',  0]]                        (61, corrected)
    G  = [p4 c1 + p5 c12,  p5 c12]                                        (62)
    Fd = diag(p6, p7)                                                     (63)

Task coordinates are the end-effector position in the plane,
``x = [l1 c1 + l2 c12, l1 s1 + l2 s12]`` (m). ``l1 = p1 g / p5 = 0.6 m`` follows from the
paper's parameters; ``l2`` is not given by the paper and defaults to 0.6 m (a project choice).
"""

from __future__ import annotations

import math
from collections import namedtuple
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from robotfb.kernels import Family, kernel
from robotfb.robots.base import Array, RobotBase
from robotfb.robots.kernel_methods import KernelMethods
from robotfb.robots.linalg import singular_rule
from robotfb.robots.validate import check_planar2

#: The model's parameters (m, kg m^2, N m, N m s/rad).
Planar2Params = namedtuple("Planar2Params", "l1 l2 p1 p2 p3 p4 p5 p6 p7")
#: Scratch: ``trig = (cos q1, sin q1, cos q2, sin q2, cos(q1 + q2), sin(q1 + q2))`` at ``qc``.
Planar2Work = namedtuple("Planar2Work", "trig qc")


class Planar2Options(BaseModel):
    """Parameters of the planar 2-link robot (paper, Section V)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    l1: float = Field(0.6, gt=0, description="length of link 1, m (= p1 g / p5 for the paper)")
    l2: float = Field(0.6, gt=0, description="length of link 2, m (not in the paper; default)")
    p1: float = Field(0.36, description="m2 l1 lc2, kg m^2")
    p2: float = Field(0.43, gt=0, description="m2 lc2^2 + I2, kg m^2")
    p3: float = Field(0.93, gt=0, description="m1 lc1^2 + m2 l1^2 + I1, kg m^2")
    p4: float = Field(22.344, description="(m1 lc1 + m2 l1) g, N m")
    p5: float = Field(5.88, description="m2 lc2 g, N m")
    p6: float = Field(1.0, ge=0, description="viscous friction of joint 1, N m s/rad")
    p7: float = Field(1.0, ge=0, description="viscous friction of joint 2, N m s/rad")
    q0: tuple[float, float] = Field((0.4, 0.4), description="default initial joints, rad")


# ----------------------------------------------------------------------------------------------
# the family kernels (robotfb.kernels.Family): sin/cos are evaluated once per configuration
# (prepare, base) and the RK4 stages rotate them by their small offsets (angle addition, within
# an ulp of libm; tested), so a control sample costs 6 libm calls instead of about 22.


@kernel
def prepare(P, W, q):
    """The trigonometric terms at ``q``."""
    T = W.trig
    T[0], T[1], T[2], T[3] = math.cos(q[0]), math.sin(q[0]), math.cos(q[1]), math.sin(q[1])
    T[4], T[5] = math.cos(q[0] + q[1]), math.sin(q[0] + q[1])
    W.qc[0], W.qc[1] = q[0], q[1]


@kernel
def task(P, W, xd, x, e):
    """``x = [l1 c1 + l2 c12, l1 s1 + l2 s12]`` (1) and ``e = xd - x`` (23)."""
    T = W.trig
    x[0] = P.l1 * T[0] + P.l2 * T[4]
    x[1] = P.l1 * T[1] + P.l2 * T[5]
    e[0], e[1] = xd[0] - x[0], xd[1] - x[1]


@kernel
def jacobian(P, W, J):
    """J (3)."""
    T = W.trig
    J[0, 0] = -P.l1 * T[1] - P.l2 * T[5]
    J[0, 1] = -P.l2 * T[5]
    J[1, 0] = P.l1 * T[0] + P.l2 * T[4]
    J[1, 1] = P.l2 * T[4]


@kernel
def near_singular(P, W, J, max_cond, info):
    """The stop rule :func:`robotfb.robots.linalg.singular_rule` on the singular values of
    the 2x2 J in closed form."""
    a, b, c, d = J[0, 0], J[0, 1], J[1, 0], J[1, 1]
    s1 = a * a + b * b + c * c + d * d
    det = abs(a * d - b * c)
    disc = math.sqrt(max(s1 * s1 - 4.0 * det * det, 0.0))
    big = math.sqrt(0.5 * (s1 + disc))
    small = det / big if big > 0 else 0.0
    return singular_rule(big, small, max_cond, info)


@kernel
def solve(P, W, J, b, out):
    """``J^{-1} b`` by the closed-form 2x2 inverse; False when J is exactly singular."""
    det = J[0, 0] * J[1, 1] - J[0, 1] * J[1, 0]
    if det == 0.0:
        return False
    b0, b1 = b[0], b[1]
    out[0] = (J[1, 1] * b0 - J[0, 1] * b1) / det
    out[1] = (J[0, 0] * b1 - J[1, 0] * b0) / det
    return True


@kernel
def jdot_w(P, W, v, w, out):
    """``Jdot(q, v) w``."""
    T = W.trig
    w1, w12 = v[0], v[0] + v[1]
    d00 = -P.l1 * T[0] * w1 - P.l2 * T[4] * w12
    d01 = -P.l2 * T[4] * w12
    d10 = -P.l1 * T[1] * w1 - P.l2 * T[5] * w12
    d11 = -P.l2 * T[5] * w12
    out[0] = d00 * w[0] + d01 * w[1]
    out[1] = d10 * w[0] + d11 * w[1]


@kernel
def mass(P, W, M):
    """M (60), corrected."""
    c2 = W.trig[2]
    M[0, 0] = P.p2 + P.p3 + 2 * P.p1 * c2
    M[0, 1] = M[1, 0] = P.p2 + P.p1 * c2
    M[1, 1] = P.p2


@kernel
def bias(P, W, v, w, out):
    """``Vm(q, v) w`` (61, corrected) ``+ G(q)`` (62)."""
    T = W.trig
    k = P.p1 * T[3]
    out[0] = (-k * v[1] * w[0] - k * (v[0] + v[1]) * w[1]) + (P.p4 * T[0] + P.p5 * T[4])
    out[1] = (k * v[0] * w[0] + 0.0 * w[1]) + P.p5 * T[4]


@kernel
def friction(P, v, out):
    """``Fd v`` (63)."""
    out[0] = P.p6 * v[0]
    out[1] = P.p7 * v[1]


@kernel
def base(P, W, q):
    """``cos q1, sin q1, cos q2, sin q2`` at the step's base (kept when q is where they are)."""
    if q[0] != W.qc[0] or q[1] != W.qc[1]:
        T = W.trig
        T[0], T[1] = math.cos(q[0]), math.sin(q[0])
        T[2], T[3] = math.cos(q[1]), math.sin(q[1])
        T[4] = T[5] = np.nan  # not valid at the new point (prepare recomputes them)
        W.qc[0], W.qc[1] = q[0], q[1]


@kernel(inline="always")
def _rotate(a, c, s, d):
    """``(cos(a + d), sin(a + d))`` from ``c = cos a``, ``s = sin a`` by angle addition.

    For ``|d| <= 0.01`` rad (an RK4 stage's offset h q'/2 below 20 rad/s for h = 1 ms), sin d
    and cos d are their Taylor polynomials to d^7 and d^6, whose truncation (< 3e-21) is far
    below double rounding; beyond it, libm at ``a + d``.
    """
    if abs(d) > 0.01:
        return math.cos(a + d), math.sin(a + d)
    d2 = d * d
    sd = d * (1.0 + d2 * (-1.0 / 6 + d2 * (1.0 / 120 - d2 * (1.0 / 5040))))
    cd = 1.0 + d2 * (-0.5 + d2 * (1.0 / 24 - d2 * (1.0 / 720)))
    return c * cd - s * sd, s * cd + c * sd


@kernel
def accel(P, W, q, dq, v, tau, qdd):
    """q'' of (12) at ``q + dq`` with the closed-form 2x2 inverse of M, its trigonometric
    terms rotated from those at ``q``, which must be the configuration of the last
    :func:`prepare` or :func:`base` (the integrators and the driver call them first: a test
    checks it against libm); False when M is not positive definite."""
    T = W.trig
    c1, s1 = _rotate(q[0], T[0], T[1], dq[0])
    c2, s2 = _rotate(q[1], T[2], T[3], dq[1])
    c12 = c1 * c2 - s1 * s2
    v0, v1 = v[0], v[1]
    k = P.p1 * s2
    h1 = -k * v1 * v0 - k * (v0 + v1) * v1 + P.p4 * c1 + P.p5 * c12 + P.p6 * v0
    h2 = k * v0 * v0 + P.p5 * c12 + P.p7 * v1
    a, b, d = P.p2 + P.p3 + 2 * P.p1 * c2, P.p2 + P.p1 * c2, P.p2
    det = a * d - b * b
    r1, r2 = tau[0] - h1, tau[1] - h2
    qdd[0] = (d * r1 - b * r2) / det
    qdd[1] = (a * r2 - b * r1) / det
    return a > 0.0 and det > 0.0


KERNELS = Family(
    prepare, task, jacobian, near_singular, solve, jdot_w, mass, bias, friction, base, accel
)


class Planar2(KernelMethods, RobotBase):
    """Planar 2-link arm of the paper's simulation (Section V, (60)-(63), corrected).

    Its model methods (``kinematics``, ``jacobian_dot``, ``task_solve``, ``mass``,
    ``coriolis``, ``gravity``, ``forward_dynamics``) evaluate the family kernels above
    (:class:`robotfb.robots.kernel_methods.KernelMethods`): one implementation of the model.
    """

    description = "planar 2-link arm of the paper, Section V, eqs. (60)-(63) corrected"
    Options = Planar2Options
    task_labels = ("x", "y")
    task_units = ("m", "m")
    kernels = KERNELS

    def __init__(
        self, options: Planar2Options | None = None, context: Any = None, **kwargs: Any
    ) -> None:
        opts = options if options is not None else Planar2Options(**kwargs)
        check_planar2(opts)
        self.options = opts
        self.name = "planar2"
        self.n = 2
        self.l1, self.l2 = opts.l1, opts.l2
        self.p = (opts.p1, opts.p2, opts.p3, opts.p4, opts.p5)
        self.Fd = np.diag([opts.p6, opts.p7])
        o = opts
        self.params = Planar2Params(o.l1, o.l2, o.p1, o.p2, o.p3, o.p4, o.p5, o.p6, o.p7)

    def work(self) -> Planar2Work:
        """Scratch of the family kernels for one run."""
        return Planar2Work(np.zeros(6), np.full(2, np.nan))

    def inverse_kinematics(self, x: Array, q_guess: Array, **_: Any) -> Array:
        """Closed-form inverse kinematics ``q = h(x)`` (4) on the elbow branch of ``q_guess``.

        Works on one point ``x`` of shape (2,) or many of shape (2, m).

        Raises
        ------
        ValueError
            When a point is out of reach.
        """
        l1, l2 = self.l1, self.l2
        x = np.asarray(x, dtype=float)
        c2 = (x[0] ** 2 + x[1] ** 2 - l1**2 - l2**2) / (2 * l1 * l2)
        if np.any(np.abs(c2) > 1):
            raise ValueError("inverse kinematics: target out of reach of the planar 2-link arm")
        sign = 1.0 if np.asarray(q_guess)[1] >= 0 else -1.0
        q2 = sign * np.arccos(c2)
        q1 = np.arctan2(x[1], x[0]) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
        # keep q1 on the same 2 pi sheet as the guess
        q1 = q1 + 2 * np.pi * np.round((np.asarray(q_guess)[0] - q1) / (2 * np.pi))
        return np.array([q1, q2])

    def default_q0(self) -> Array:
        """The paper's q(0) = [0.4, 0.4] rad unless configured."""
        return np.array(self.options.q0, dtype=float)

    def describe(self) -> dict[str, Any]:
        """Model parameters for the settings table."""
        o = self.options
        return {
            "model": "analytic (60)-(63), corrected M and Vm",
            "l1 [m]": o.l1,
            "l2 [m] (not in the paper; project default 0.6)": o.l2,
            "p1..p5": [o.p1, o.p2, o.p3, o.p4, o.p5],
            "Fd = diag(p6, p7)": [o.p6, o.p7],
        }
