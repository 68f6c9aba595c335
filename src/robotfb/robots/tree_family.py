"""The robot-family kernels of URDF robots (:data:`robotfb.kernels.Family`) over the rigid-body
kernels of :mod:`robotfb.robots.tree`.

A URDF robot's family parameters are the flat arrays of :func:`robotfb.robots.tree.tree_of`
(:data:`TreeParams`); its scratch is a :data:`TreeWork`. The task-space parts live here: the
pose task's coordinates and orientation error (SO(3) log and exp maps) and the damped
pseudo-inverse of a redundant robot (the Python methods of
:class:`robotfb.robots.urdf.UrdfRobot` call these kernels too); the singularity test of the
stop rule is :func:`robotfb.robots.linalg.near_singular`.
"""

from __future__ import annotations

import math
from collections import namedtuple
from typing import Any

import numpy as np

from robotfb.kernels import Family, kernel
from robotfb.robots import linalg, tree
from robotfb.robots.planar2 import _rotate

#: the arrays of :class:`robotfb.robots.tree.Tree`
TreeParams = namedtuple("TreeParams", "TI TF TG TK")

# Rows of the stacked scratch arrays of TreeWork (a record of few arrays compiles much faster:
# numba passes a record's arrays one by one, at every call site of every kernel taking it).
_S, _V, _WV, _A, _F = range(5)  # B6: motion subspaces, Newton-Euler passes V, W, A, F
_IC, _CC = range(2)  # IN: link and composite inertias
_B, _QS, _QC, _QB = range(4)  # VN: forward-dynamics rhs, stage q, memo q, step base q
_RE, _R1, _R2 = range(3)  # R3: frame rotation, two rotation scratches
_CB, _CST = range(2)  # CS: (cos, sin) of the step's base and of the configuration set up
# sm: frame position pe [0:3], rotation vector r3 [3:6], Jdot w (6 rows) jd [6:12], ym [12:]
# iw (int64): kc [0:4] (memo valid, address of the TF it came from, M holds M(qc), AL[0]
# holds the LU factor of task_solve for Jf), LU pivots piv [4:]


class TreeWork(namedtuple("TreeWork", "R p B6 IN M VN R3 sm J6 AL Jt Jf iw CS")):
    """Scratch of the URDF family kernels for one run (made by :func:`work_of`).

    ``R`` (n+1, 3, 3) and ``p`` (n+1, 3): joint frames; ``B6`` (5, n+1, 6): motion subspaces
    ``S`` and the Newton-Euler passes ``V, Wv, A, F``; ``IN`` (2, n+1, 10): link and composite
    inertias ``IC, CC``; ``M`` (n, n) and ``VN`` (4, n): M and the rhs ``b`` of the forward
    dynamics, the stage configuration ``qs``, the memo's ``qc`` and the step's base ``qb``;
    ``R3`` (3, 3, 3): the frame rotation ``Re`` and rotations ``R1, R2``; ``sm``: frame
    position ``pe``, rotation vector ``r3``, ``jd`` (6 rows of Jdot w), ``ym`` (m); ``J6`` (6,
    n): the frame Jacobian; ``AL`` (2, m, max(m, n)): the solves' matrix ``Am`` and ``L2``;
    ``Jt`` (n, m), ``Jf`` (m, n); ``iw`` (int64): memo flags ``kc`` and pivots ``piv``;
    ``CS`` (2, n, 2): (cos, sin) of the step's base ``CB`` and of a stage ``CSt``.

    The kernels index the stacked arrays with the module's row constants; the properties
    give Python code the same arrays by name.
    """

    __slots__ = ()

    S = property(lambda w: w.B6[_S])
    V = property(lambda w: w.B6[_V])
    Wv = property(lambda w: w.B6[_WV])
    A = property(lambda w: w.B6[_A])
    F = property(lambda w: w.B6[_F])
    IC = property(lambda w: w.IN[_IC])
    CC = property(lambda w: w.IN[_CC])
    b = property(lambda w: w.VN[_B])
    qs = property(lambda w: w.VN[_QS])
    qc = property(lambda w: w.VN[_QC])
    qb = property(lambda w: w.VN[_QB])
    Re = property(lambda w: w.R3[_RE])
    R1 = property(lambda w: w.R3[_R1])
    R2 = property(lambda w: w.R3[_R2])
    pe = property(lambda w: w.sm[0:3])
    r3 = property(lambda w: w.sm[3:6])
    jd = property(lambda w: w.sm[6:12])
    ym = property(lambda w: w.sm[12:])
    Am = property(lambda w: w.AL[0])
    L2 = property(lambda w: w.AL[1])
    kc = property(lambda w: w.iw[0:4])
    piv = property(lambda w: w.iw[4:])
    CB = property(lambda w: w.CS[_CB])
    CSt = property(lambda w: w.CS[_CST])


def params_of(robot: Any) -> TreeParams:
    """The family record of a URDF robot (one that
    :func:`robotfb.robots.urdf.unsupported_model` accepts)."""
    t = tree.tree_of(robot)
    return TreeParams(t.TI, t.TF, t.TG, t.TK)


def work_of(P: TreeParams) -> TreeWork:
    """Scratch of the kernels for one run."""
    n, mt = P.TI.shape[0] - 1, int(P.TK[2])
    z = np.zeros
    R = z((n + 1, 3, 3))
    R[0] = np.eye(3)
    VN = z((4, n))
    VN[_QB] = np.nan
    return TreeWork(
        R, z((n + 1, 3)), z((5, n + 1, 6)), z((2, n + 1, 10)), z((n, n)), VN, z((3, 3, 3)),
        z(12 + mt), z((6, n)), z((2, mt, max(mt, n))), z((n, mt)), z((mt, n)),
        np.zeros(4 + mt, dtype=np.int64), z((2, n, 2)),
    )  # fmt: skip


# ----------------------------------------------------------------------------------------------
# rotations


@kernel
def log3(R, out):
    """The SO(3) log map: the rotation vector of ``R`` (rad), angle in [0, pi].

    ``theta = atan2(|vee(R - R^T)| / 2, (tr R - 1) / 2)`` (accurate at every angle, where
    ``acos`` loses half the digits near 0 and pi). Away from pi the vector is
    ``theta / sin(theta) vee(R - R^T) / 2``, as Pinocchio's log3; near pi the axis comes from
    the largest column of the symmetric part ``(R + R^T)/2 - cos(theta) I = (1 - cos) a a^T``
    and its sign from the antisymmetric part.
    """
    s0 = 0.5 * (R[2, 1] - R[1, 2])
    s1 = 0.5 * (R[0, 2] - R[2, 0])
    s2 = 0.5 * (R[1, 0] - R[0, 1])
    sn = math.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    theta = math.atan2(sn, c)
    if theta < math.pi - 1e-2:
        t = theta / sn if theta > 1e-5 else 1.0 + theta * theta / 6.0
        out[0], out[1], out[2] = t * s0, t * s1, t * s2
        return
    k = 0
    for i in range(1, 3):
        if R[i, i] > R[k, k]:
            k = i
    omc = 1.0 - c
    ak = math.sqrt(max((R[k, k] - c) / omc, 0.0))
    d = omc * ak
    a0 = (0.5 * (R[0, k] + R[k, 0]) - (c if k == 0 else 0.0)) / d
    a1 = (0.5 * (R[1, k] + R[k, 1]) - (c if k == 1 else 0.0)) / d
    a2 = (0.5 * (R[2, k] + R[k, 2]) - (c if k == 2 else 0.0)) / d
    if a0 * s0 + a1 * s1 + a2 * s2 < 0.0:
        a0, a1, a2 = -a0, -a1, -a2
    out[0], out[1], out[2] = theta * a0, theta * a1, theta * a2


@kernel
def exp3(r, R):
    """Rotation matrix of the rotation vector ``r`` (rad), Rodrigues' formula."""
    theta2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2]
    theta = math.sqrt(theta2)
    if theta > 1e-5:
        a = math.sin(theta) / theta
        b = (1.0 - math.cos(theta)) / theta2
    else:
        a = 1.0 - theta2 / 6.0
        b = 0.5 - theta2 / 24.0
    x, y, z = r[0], r[1], r[2]
    R[0, 0] = 1.0 - b * (y * y + z * z)
    R[1, 1] = 1.0 - b * (x * x + z * z)
    R[2, 2] = 1.0 - b * (x * x + y * y)
    R[0, 1] = b * x * y - a * z
    R[1, 0] = b * x * y + a * z
    R[0, 2] = b * x * z + a * y
    R[2, 0] = b * x * z - a * y
    R[1, 2] = b * y * z - a * x
    R[2, 1] = b * y * z + a * x


# ----------------------------------------------------------------------------------------------
# task space


@kernel(inline="always")  # as when it was written inside task_x_e: no call per sample
def orientation_error(R0, xr, Re, out, R1, R2):
    """The pose task's orientation error ``log3(Rd Re^T)`` (world frame) into ``out`` (3), with
    ``Rd = R0 exp3(xr)``: ``R0`` (9, row-major) the orientation at the robot's q0, ``xr`` the
    desired rotation vector relative to it, ``Re`` the frame's rotation; ``R1``, ``R2`` (3, 3)
    scratch."""
    exp3(xr, R1)
    for r in range(3):  # R2 = R0 exp3(xr)
        for c in range(3):
            R2[r, c] = R0[3 * r] * R1[0, c] + R0[1 + 3 * r] * R1[1, c] + (R0[2 + 3 * r] * R1[2, c])
    for r in range(3):  # R1 = Rd Re^T
        for c in range(3):
            R1[r, c] = R2[r, 0] * Re[c, 0] + R2[r, 1] * Re[c, 1] + R2[r, 2] * Re[c, 2]
    log3(R1, out)


@kernel
def task_x_e(TG, TK, Re, pe, xd, x, e, R1, R2, r3):
    """Task coordinates ``x`` and error ``e = xd - x`` of the frame at ``(Re, pe)``; for the
    pose task ``x = [p; log3(R0^T R)]`` and the orientation error is ``log3(Rd R^T)`` with
    ``Rd = R0 exp3(xd_rot)``, as :class:`robotfb.robots.urdf.UrdfRobot` defines them."""
    mt = TK[2]
    if TK[1] == tree.TASK_POSE:
        for r in range(3):
            x[r] = pe[r]
            e[r] = xd[r] - pe[r]
        for r in range(3):  # R1 = R0^T Re
            for c in range(3):
                R1[r, c] = TG[15 + r] * Re[0, c] + TG[18 + r] * Re[1, c] + TG[21 + r] * Re[2, c]
        log3(R1, r3)
        x[3], x[4], x[5] = r3[0], r3[1], r3[2]
        orientation_error(TG[15:24], xd[3:6], Re, r3, R1, R2)
        e[3], e[4], e[5] = r3[0], r3[1], r3[2]
    else:
        for r in range(mt):
            x[r] = pe[TK[4 + r]]
            e[r] = xd[r] - x[r]


@kernel
def task_solve(lam2, redundant, J, b, out, A, y, piv, Jf, kc):
    """``J^{-1} b``, or ``J^T (J J^T + lam2 I)^{-1} b`` when ``redundant`` (the damped
    pseudo-inverse, ``lam2 = lambda^2``; ``b`` is overwritten); False when the matrix is exactly
    singular.

    The LU factor stays in ``A`` (``kc[3] = 1``, ``Jf`` the J it belongs to) and is reused
    while J is unchanged: the controller solves twice with one J per sample, and the second
    solve is then the substitution alone (the same arithmetic as a fresh factorisation)."""
    mt, n = J.shape
    same = kc[3] == 1
    r = 0
    while same and r < mt:
        for c in range(n):
            if J[r, c] != Jf[r, c]:
                same = False
        r += 1
    if not same:
        kc[3] = 0
        for r in range(mt):
            for c in range(n):
                Jf[r, c] = J[r, c]
        if not redundant:
            for r in range(mt):
                for c in range(n):
                    A[r, c] = J[r, c]
        else:
            for r in range(mt):  # J J^T + lambda^2 I (symmetric)
                for c in range(r + 1):
                    s = 0.0
                    for i in range(n):
                        s += J[r, i] * J[c, i]
                    A[r, c] = s
                    A[c, r] = s
                A[r, r] += lam2
        if not linalg.lu_factor(A, mt, piv):
            return False
        kc[3] = 1
    for r in range(mt):
        y[r] = b[r]
    if not redundant:
        linalg.lu_subst(A, mt, piv, y, out)
        return True
    linalg.lu_subst(A, mt, piv, y, b)  # b <- (J J^T + lambda^2 I)^{-1} b
    for i in range(n):
        s = 0.0
        for r in range(mt):
            s += J[r, i] * b[r]
        out[i] = s
    return True


# ----------------------------------------------------------------------------------------------
# the family


@kernel(inline="always")
def _memo_holds(P, W, q):
    """True when the memo holds the configuration terms at ``q`` (of this robot's arrays)."""
    same = W.iw[0] == 1 and W.iw[1] == P.TF.ctypes.data
    i = 0
    while same and i < q.size:
        same = q[i] == W.VN[_QC, i]
        i += 1
    return same


@kernel(inline="always")
def _configure(P, W, q):
    """Joint frames and link and composite inertias at ``q`` into the memo, from the joints'
    cos and sin in ``CSt`` (filled by the caller)."""
    tree.fk(P.TI, P.TF, q, W.R, W.p, W.B6[_S], W.CS[_CST])
    tree.inertias(P.TF, W.R, W.p, W.IN[_IC])
    tree.composite(P.TI, W.IN[_IC], W.IN[_CC])
    for i in range(q.size):
        W.VN[_QC, i] = q[i]
    W.iw[0], W.iw[1], W.iw[2] = 1, P.TF.ctypes.data, 0


@kernel
def prepare(P, W, q):
    """Joint frames, the end-effector pose and the link and composite inertias at ``q``."""
    if not _memo_holds(P, W, q):
        tree.trig(q, W.CS[_CST])
        _configure(P, W, q)
    tree.frame_pose(P.TG, P.TK, W.R, W.p, W.R3[_RE], W.sm[0:3])


@kernel
def task(P, W, xd, x, e):
    """x (1) and e (23) of the prepared pose."""
    task_x_e(P.TG, P.TK, W.R3[_RE], W.sm[0:3], xd, x, e, W.R3[_R1], W.R3[_R2], W.sm[3:6])


@kernel
def jacobian(P, W, J):
    """The task rows of the frame Jacobian (LOCAL_WORLD_ALIGNED)."""
    tree.frame_jacobian(P.TI, P.TK, W.B6[_S], W.sm[0:3], W.J6)
    mt, n = J.shape
    for r in range(mt):
        for c in range(n):
            J[r, c] = W.J6[P.TK[4 + r], c]


@kernel
def near_singular(P, W, J, max_cond, info):
    """:func:`robotfb.robots.linalg.near_singular` (its scratch is that of
    :func:`task_solve`'s factor)."""
    W.iw[3] = 0
    return linalg.near_singular(J, max_cond, W.AL[0], W.AL[1], W.Jt, info)


@kernel
def solve(P, W, J, b, out):
    """:func:`task_solve` (``b`` is overwritten)."""
    return task_solve(P.TG[24], P.TK[3] != 0, J, b, out, W.AL[0], W.sm[12:], W.iw[4:], W.Jf,
                      W.iw[0:4])  # fmt: skip


@kernel
def jdot_w(P, W, v, w, out):
    """The task rows of ``Jdot(q, v) w``."""
    tree.velocities(P.TI, W.B6[_S], v, W.B6[_V])
    tree.jdot_times(P.TI, P.TK, W.B6[_S], W.B6[_V], W.sm[0:3], w, W.sm[6:12])
    for r in range(out.size):
        out[r] = W.sm[6 + P.TK[4 + r]]


@kernel
def mass(P, W, M):
    """M(q) by CRBA (kept in the memo: the plant's first RK4 stage at the same q reuses it)."""
    tree.crba(P.TI, P.TF, W.B6[_S], W.IN[_CC], W.M)
    n = M.shape[0]
    for i in range(n):
        for j in range(n):
            M[i, j] = W.M[i, j]
    W.iw[2] = 1


@kernel
def bias(P, W, v, w, out):
    """``Vm(q, v) w + G(q)`` by one Newton-Euler pass."""
    tree.bilinear_rnea(P.TI, P.TG, W.B6[_S], W.IN[_IC], v, w, True, out, W.B6[_V], W.B6[_WV],
                       W.B6[_A], W.B6[_F])  # fmt: skip


@kernel
def friction(P, v, out):
    """``Fd v`` (viscous joint damping)."""
    for i in range(v.size):
        out[i] = P.TF[i + 1, 29] * v[i]


@kernel
def base(P, W, q):
    """``cos q``, ``sin q`` at the step's base, for :func:`accel`'s stages."""
    for i in range(q.size):
        W.VN[_QB, i] = q[i]
        W.CS[_CB, i, 0], W.CS[_CB, i, 1] = math.cos(q[i]), math.sin(q[i])


@kernel
def accel(P, W, q, dq, v, tau, qdd):
    """Forward dynamics (12) at ``q + dq`` by CRBA and a Cholesky solve; False when M is not
    positive definite.

    The configuration terms (joint frames, inertias and, after :func:`mass`, M itself) are
    taken from the memo when ``q + dq`` is exactly the configuration they were computed at:
    with an exact reading the controller's and the plant's first RK4 stage share them (the
    same arithmetic on the same numbers, so the results are bit for bit those of a fresh
    evaluation)."""
    n = q.size
    based = True  # q is the base of the last :func:`base` call: the stage's trigonometry by
    for i in range(n):  # angle addition from there (planar2's _rotate: equal to rounding)
        W.VN[_QS, i] = q[i] + dq[i]
        based = based and q[i] == W.VN[_QB, i]
    qs = W.VN[_QS]
    if not _memo_holds(P, W, qs):
        if based:
            for i in range(n):
                W.CS[_CST, i, 0], W.CS[_CST, i, 1] = _rotate(
                    q[i], W.CS[_CB, i, 0], W.CS[_CB, i, 1], dq[i]
                )
        else:
            tree.trig(qs, W.CS[_CST])
        _configure(P, W, qs)
    have_m = W.iw[2] == 1
    W.iw[2] = 0  # W.M is factorised below
    return tree.forward_dynamics_at(P.TI, P.TF, P.TG, v, tau, qdd, W.B6[_S], W.IN[_IC],
                                    W.IN[_CC], W.B6[_V], W.B6[_A], W.B6[_F], W.M, W.VN[_B],
                                    have_m)  # fmt: skip


KERNELS = Family(
    prepare, task, jacobian, near_singular, solve, jdot_w, mass, bias, friction, base, accel
)
