"""Closed-loop terms of Theorem 1 for the planar 2-link arm, in a form fit for certified bounds.

Every function here is written once with ``+ - * /``, :func:`~robotfb.theorem.interval.sin`,
``cos``, ``sqrt`` on 2-vectors (tuples) and 2 x 2 matrices (tuples of rows), so it evaluates on
float arrays (sample points), on :class:`~robotfb.theorem.interval.Interval` boxes (certified
enclosures) and on :class:`~robotfb.theorem.interval.Dual` (enclosures of Jacobians).

The structure used (``paper/EQUATIONS.md``; ``w = J^{-1}(xd' + alpha e)``, model = plant):

* ``Omega2 = B(t, q) qt'`` (33) with ``B = -M P - alpha M + Vm(q, w) + Fd``,
  ``P u = J^{-1} Jdot(q, u) w`` (for this arm ``Vm(q, u) w = Vm(q, w) u``);
* ``N = N0 + L [r; qt; s] - M^{-1} Vm(q, r) r`` (41) with, for ``v = 0``,
  ``N0 = g + K e``, ``g = J^{-1}(xd'' - Jdot(q, w) w)``, ``K = M^{-1} J^T - alpha^2 J^{-1}``, and
  ``L = M^{-1} [Kc - B + 2 Vm(q, w) + Fd | alpha B | Kc - B]``, so ``Nb = N - qd''`` (42)
  is ``c0 + L v - M^{-1} Vm(q, r) r`` with ``c0 = N0 - qd''``;
* the desired motion from ``xd`` algebraically: ``cos q2 = (|xd|^2 - l1^2 - l2^2)/(2 l1 l2)``,
  ``sin q2 = branch sqrt(1 - cos^2 q2)``, and ``q1`` by rotating ``xd / |xd|`` back by the
  angle of ``(l1 + l2 cos q2, l2 sin q2)``; ``qd' = J^{-1} xd'``,
  ``qd'' = J^{-1}(xd'' + sum_k l_k w_k(qd')^2 u_k)``,
  ``qd''' = J^{-1}(xd''' + sum_k l_k (3 w_k(qd') w_k(qd'') u_k + w_k(qd')^3 u_k^perp))``
  (``u_1 = (cos q1, sin q1)``, ``u_2`` at ``q1 + q2``, ``w_1(a) = a1``, ``w_2(a) = a1 + a2``).

``tests/test_certified.py`` checks these forms against the controller and plant code
(:func:`robotfb.theorem.sampled.loop_terms`) at random states.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

from robotfb.theorem.interval import Dual, Interval, Scalar, cos, sin, sqr, sqrt

Vec = tuple[Scalar, Scalar]
Mat = tuple[Vec, Vec]


def cmul(like: Scalar, *f: float) -> Scalar:
    """The product of float constants ``f``: enclosed with outward rounding when ``like`` is an
    interval or a dual (a certified evaluation), the float product otherwise."""
    if isinstance(like, Interval | Dual):
        out = Interval(f[0])
        for x in f[1:]:
            out = out * Interval(x)
        return out
    out_f = f[0]
    for x in f[1:]:
        out_f = out_f * x
    return out_f


def cadd(like: Scalar, a: Scalar, b: Scalar) -> Scalar:
    """``a + b`` of float constants, enclosed like :func:`cmul`."""
    return Interval.of(a) + Interval.of(b) if isinstance(like, Interval | Dual) else a + b


def cpow(like: Scalar, a: float, k: int) -> Scalar:
    """``a ** k`` (k >= 0) of a float constant, enclosed like :func:`cmul`."""
    if not isinstance(like, Interval | Dual):
        return a**k
    return cmul(like, 1.0, *([a] * k))


@dataclass(frozen=True)
class Plant2:
    """Planar arm, gains and sinusoidal trajectory ``c + a sin(w t + ph)`` of one check."""

    l1: float
    l2: float
    p1: float
    p2: float
    p3: float
    fd: tuple[float, float]
    alpha: float
    kc: tuple[float, float]
    center: tuple[float, float]
    amplitude: tuple[float, float]
    omega: tuple[float, float]
    phase: tuple[float, float]
    branch: float  # +1: sin q2 > 0 along qd, -1: sin q2 < 0
    phase_tol: float = 0.0  # the phases are known to within this (e.g. cos = sin(. + pi/2))


class Trig(NamedTuple):
    """cos/sin of q1, q2 and q1 + q2."""

    c1: Scalar
    s1: Scalar
    c2: Scalar
    s2: Scalar
    c12: Scalar
    s12: Scalar


# -- small linear algebra on tuples -------------------------------------------------------------


def mv(A: Mat, x: Vec) -> Vec:
    """``A x``."""
    return (A[0][0] * x[0] + A[0][1] * x[1], A[1][0] * x[0] + A[1][1] * x[1])


def mm(A: Mat, B: Mat) -> Mat:
    """``A B``."""
    return (
        (A[0][0] * B[0][0] + A[0][1] * B[1][0], A[0][0] * B[0][1] + A[0][1] * B[1][1]),
        (A[1][0] * B[0][0] + A[1][1] * B[1][0], A[1][0] * B[0][1] + A[1][1] * B[1][1]),
    )


def madd(*mats: Mat) -> Mat:
    """Sum of matrices."""
    return tuple(  # type: ignore[return-value]
        tuple(sum((m[i][j] for m in mats[1:]), start=mats[0][i][j]) for j in range(2))
        for i in range(2)
    )


def mscale(k: Any, A: Mat) -> Mat:
    """``k A``."""
    return ((k * A[0][0], k * A[0][1]), (k * A[1][0], k * A[1][1]))


def mT(A: Mat) -> Mat:
    """Transpose."""
    return ((A[0][0], A[1][0]), (A[0][1], A[1][1]))


def vsub(a: Vec, b: Vec) -> Vec:
    """``a - b``."""
    return (a[0] - b[0], a[1] - b[1])


def vadd(a: Vec, b: Vec) -> Vec:
    """``a + b``."""
    return (a[0] + b[0], a[1] + b[1])


def diag(d: tuple[float, float]) -> Mat:
    """Diagonal matrix."""
    return ((d[0], 0.0), (0.0, d[1]))


# -- kinematics and dynamics --------------------------------------------------------------------


def trig_q(q1: Scalar, q2: Scalar) -> Trig:
    """Trig values at joint angles (boxes, points or duals)."""
    return Trig(cos(q1), sin(q1), cos(q2), sin(q2), cos(q1 + q2), sin(q1 + q2))


def trig_q2(q2: Scalar) -> Trig:
    """Trig values at ``(0, q2)``: the arm in the frame of its first link."""
    c2, s2 = cos(q2), sin(q2)
    return Trig(1.0 + 0.0 * c2, 0.0 * c2, c2, s2, c2, s2)


def xd_rotated(p: Plant2, t: Scalar, psi: Scalar, order: int) -> list[Vec]:
    """``xd, ..., xd^(order)`` in the frame of link 1 when ``q1 = angle(xd(t)) - psi``.

    Every term of the loop is invariant under a rotation of the plane, so the loop at
    ``(t, q1, q2)`` equals the loop at ``(0, q2)`` with the task vectors rotated by ``-q1``,
    i.e. by ``psi`` after being expressed in the frame of ``xd(t)`` itself (components along
    ``xd / |xd|`` and across it). Boxes in ``(t, psi, q2)`` avoid the cancellation between the
    rotation by ``q1`` in ``J`` and its inverse in ``J^{-1}``.
    """
    xs = xd_derivs(p, t, order)
    x0 = xs[0]
    n = sqrt(sqr(x0[0]) + sqr(x0[1]))
    ux, uy = x0[0] / n, x0[1] / n
    cp, sp = cos(psi), sin(psi)
    out: list[Vec] = [(n * cp, n * sp)]
    for v in xs[1:]:
        a = v[0] * ux + v[1] * uy
        b = ux * v[1] - uy * v[0]
        out.append((cp * a - sp * b, sp * a + cp * b))
    return out


def trig_path(p: Plant2, x: Vec) -> Trig:
    """Trig values of the inverse kinematics of task point ``x`` on ``p.branch`` (closed form)."""
    l1, l2 = p.l1, p.l2
    rho2 = sqr(x[0]) + sqr(x[1])
    c2 = (rho2 - cadd(rho2, *(cmul(rho2, l, l) for l in (l1, l2)))) / cmul(rho2, 2.0, l1, l2)
    s2 = p.branch * sqrt(1.0 - sqr(c2))
    rho = sqrt(rho2)
    cb, sb = (l1 + l2 * c2) / rho, l2 * s2 / rho
    c1 = (x[0] * cb + x[1] * sb) / rho
    s1 = (x[1] * cb - x[0] * sb) / rho
    return Trig(c1, s1, c2, s2, c1 * c2 - s1 * s2, s1 * c2 + c1 * s2)


def fk(p: Plant2, tr: Trig) -> Vec:
    """End-effector position (1), m."""
    return (p.l1 * tr.c1 + p.l2 * tr.c12, p.l1 * tr.s1 + p.l2 * tr.s12)


def jac(p: Plant2, tr: Trig) -> Mat:
    """Jacobian J (3), m/rad."""
    return (
        (-p.l1 * tr.s1 - p.l2 * tr.s12, -p.l2 * tr.s12),
        (p.l1 * tr.c1 + p.l2 * tr.c12, p.l2 * tr.c12),
    )


def jinv(p: Plant2, tr: Trig) -> Mat:
    """``J^{-1}`` with ``det J = l1 l2 sin q2``, rad/m."""
    det = cmul(tr.s2, p.l1, p.l2) * tr.s2
    return (
        (p.l2 * tr.c12 / det, p.l2 * tr.s12 / det),
        (-(p.l1 * tr.c1 + p.l2 * tr.c12) / det, -(p.l1 * tr.s1 + p.l2 * tr.s12) / det),
    )


def jdot_sum(p: Plant2, tr: Trig, a1: Scalar, a2: Scalar) -> Vec:
    """``l1 a1 u_1 + l2 a2 u_2`` (so ``Jdot(q, v) w = -jdot_sum(v1 w1, (v1+v2)(w1+w2))``)."""
    return (p.l1 * a1 * tr.c1 + p.l2 * a2 * tr.c12, p.l1 * a1 * tr.s1 + p.l2 * a2 * tr.s12)


def mass(p: Plant2, tr: Trig) -> Mat:
    """Inertia matrix M (60), kg m^2."""
    m12 = p.p2 + p.p1 * tr.c2
    return ((cadd(tr.c2, p.p2, p.p3) + 2 * p.p1 * tr.c2, m12), (m12, p.p2 + 0.0 * tr.c2))


def minv(p: Plant2, tr: Trig) -> Mat:
    """``M^{-1}`` with ``det M = p2 p3 - p1^2 cos^2 q2``."""
    det = cmul(tr.c2, p.p2, p.p3) - cmul(tr.c2, p.p1, p.p1) * sqr(tr.c2)
    m12 = -(p.p2 + p.p1 * tr.c2) / det
    return ((p.p2 / det, m12), (m12, (cadd(tr.c2, p.p2, p.p3) + 2 * p.p1 * tr.c2) / det))


def mass_eig_min(p: Plant2, c2: Scalar) -> Scalar:
    """Smallest eigenvalue of M as a function of ``cos q2``."""
    half_diff = 0.5 * (p.p3 + 2 * p.p1 * c2)
    mean = p.p2 + 0.5 * (p.p3 + 2 * p.p1 * c2)
    return mean - sqrt(sqr(half_diff) + sqr(p.p2 + p.p1 * c2))


def sigma_min_J(p: Plant2, c2: Scalar) -> Scalar:
    """Smallest singular value of J, a function of ``cos q2`` only (J^T J is), m/rad."""
    l1, l2 = p.l1, p.l2
    l22, l12 = cmul(c2, l2, l2), cmul(c2, l1, l2)
    g12 = l22 + l12 * c2
    half_diff = 0.5 * (cmul(c2, l1, l1) + 2 * l12 * c2)
    mean = l22 + half_diff
    return sqrt(mean - sqrt(sqr(half_diff) + sqr(g12)))


def vm(p: Plant2, tr: Trig, v: Vec) -> Mat:
    """Centripetal-Coriolis matrix Vm(q, v) (61)."""
    k = p.p1 * tr.s2
    return ((-(k * v[1]), -(k * (v[0] + v[1]))), (k * v[0], 0.0 * k))


def xd_derivs(p: Plant2, t: Scalar, order: int) -> list[Vec]:
    """``xd, xd', ..., xd^(order)`` at ``t`` (the sinusoid of the paper's trajectory)."""
    out: list[list[Scalar]] = [[], []]
    for i in range(2):
        ph = p.phase[i]
        if p.phase_tol > 0 and isinstance(t, Interval | Dual):
            ph = Interval(ph - p.phase_tol, ph + p.phase_tol)
        arg = p.omega[i] * t + ph
        s, c = sin(arg), cos(arg)
        cycle = (s, c, -s, -c)
        for k in range(order + 1):
            val = (p.amplitude[i] * cpow(t, p.omega[i], k)) * cycle[k % 4]
            out[i].append(val + p.center[i] if k == 0 else val)
    return [(out[0][k], out[1][k]) for k in range(order + 1)]


# -- the closed loop ----------------------------------------------------------------------------


class Loop(NamedTuple):
    """Terms at ``(t, q)`` (see the module docstring)."""

    e: Vec
    w: Vec
    B: Mat
    Minv: Mat
    N0: Vec
    Lr: Mat
    Lqt: Mat
    Ls: Mat


def loop_at(
    p: Plant2, t: Scalar, tr: Trig, xd: list[Vec] | None = None, *, cancel: bool = False
) -> Loop:
    """``e, w, B, M^{-1}, N0`` and the blocks of L at time ``t`` and joint trig values ``tr``.

    With ``cancel`` the blocks of L are computed with ``M^{-1} M`` cancelled (``M^{-1} B =
    -P - alpha I + M^{-1}(Vm(q, w) + Fd)``, :func:`l_blocks_cancelled`): equal in exact
    arithmetic, much tighter as interval enclosures (``M`` and ``M^{-1}`` over a box do not
    know they are inverses); the float values differ by rounding only.
    """
    x0, x1, x2 = (xd if xd is not None else xd_derivs(p, t, 2))[:3]
    a = p.alpha
    e = vsub(x0, fk(p, tr))
    Ji = jinv(p, tr)
    w = mv(Ji, (x1[0] + a * e[0], x1[1] + a * e[1]))
    w12 = w[0] + w[1]
    col1 = mv(Ji, jdot_sum(p, tr, w[0], w12))
    col2 = mv(Ji, jdot_sum(p, tr, 0.0 * w[0], w12))
    Pm = ((-col1[0], -col2[0]), (-col1[1], -col2[1]))  # J^{-1} Jdot(q, e_j) w
    M, Mi, Vw, Fd = mass(p, tr), minv(p, tr), vm(p, tr, w), diag(p.fd)
    B = madd(mscale(-1.0, mm(M, Pm)), mscale(-a, M), Vw, Fd)
    g = mv(Ji, vadd(x2, jdot_sum(p, tr, sqr(w[0]), sqr(w12))))
    K = madd(mm(Mi, mT(jac(p, tr))), mscale(-(a * a), Ji))
    N0 = vadd(g, mv(K, e))
    if cancel:
        return Loop(e, w, B, Mi, N0, *l_blocks_cancelled(p, Mi, Pm, Vw, w[0]))
    KmB = madd(diag(p.kc), mscale(-1.0, B))
    Lr = mm(Mi, madd(KmB, mscale(2.0, Vw), Fd))
    return Loop(e, w, B, Mi, N0, Lr, mm(Mi, mscale(a, B)), mm(Mi, KmB))


def l_blocks_cancelled(p: Plant2, Mi: Mat, Pm: Mat, Vw: Mat, like: Scalar) -> tuple[Mat, Mat, Mat]:
    """The blocks of L (41) with ``M^{-1} M`` cancelled: with ``B = -M P - alpha M + Vm(q, w) +
    Fd``, ``Lr = M^{-1}(Kc + Vm(q, w)) + P + alpha I``, ``Lqt = alpha (M^{-1}(Vm(q, w) + Fd) -
    P - alpha I)``, ``Ls = M^{-1}(Kc - Vm(q, w) - Fd) + P + alpha I``."""
    a = p.alpha
    zero = 0.0 * like
    aI = ((a + zero, zero), (zero, a + zero))
    Kc, Fd = diag(p.kc), diag(p.fd)
    Lr = madd(mm(Mi, madd(Kc, Vw)), Pm, aI)
    Lqt = mscale(a, madd(mm(Mi, madd(Vw, Fd)), mscale(-1.0, Pm), mscale(-1.0, aI)))
    Ls = madd(mm(Mi, madd(Kc, mscale(-1.0, Vw), mscale(-1.0, Fd))), Pm, aI)
    return Lr, Lqt, Ls


def g_term(p: Plant2, t: Scalar, tr: Trig, xd: list[Vec]) -> Vec:
    """``g = J^{-1}(xd'' - Jdot(q, w) w)``: ``N0`` without ``K e`` (for mean-value forms)."""
    x0, x1, x2 = xd[:3]
    a = p.alpha
    e = vsub(x0, fk(p, tr))
    Ji = jinv(p, tr)
    w = mv(Ji, (x1[0] + a * e[0], x1[1] + a * e[1]))
    return mv(Ji, vadd(x2, jdot_sum(p, tr, sqr(w[0]), sqr(w[0] + w[1]))))


def k_matrix(p: Plant2, tr: Trig) -> Mat:
    """``K = M^{-1} J^T - alpha^2 J^{-1}``."""
    return madd(mm(minv(p, tr), mT(jac(p, tr))), mscale(-(p.alpha * p.alpha), jinv(p, tr)))


def nb_quadratic(p: Plant2, tr: Trig, Mi: Mat, r: Vec) -> Vec:
    """``M^{-1} Vm(q, r) r``."""
    return mv(Mi, mv(vm(p, tr, r), r))


class Path(NamedTuple):
    """Desired motion at ``t``: trig values of qd and qd', qd'', qd'''."""

    tr: Trig
    qd1: Vec
    qd2: Vec
    qd3: Vec


def path_at(p: Plant2, xd: list[Vec]) -> Path:
    """qd and its derivatives from ``xd, ..., xd'''`` (closed form, module docstring)."""
    x0, x1, x2, x3 = xd[:4]
    tr = trig_path(p, x0)
    Ji = jinv(p, tr)
    v = mv(Ji, x1)
    o1, o2 = v[0], v[0] + v[1]
    a = mv(Ji, vadd(x2, jdot_sum(p, tr, sqr(o1), sqr(o2))))
    a1, a2 = a[0], a[0] + a[1]
    k1, k2 = 3.0 * o1 * a1, 3.0 * o2 * a2
    c1, c2 = sqr(o1) * o1, sqr(o2) * o2
    rhs = (
        x3[0] + p.l1 * (k1 * tr.c1 - c1 * tr.s1) + p.l2 * (k2 * tr.c12 - c2 * tr.s12),
        x3[1] + p.l1 * (k1 * tr.s1 + c1 * tr.c1) + p.l2 * (k2 * tr.s12 + c2 * tr.c12),
    )
    return Path(tr, v, a, mv(Ji, rhs))
