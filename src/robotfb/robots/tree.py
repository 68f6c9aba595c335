"""Compiled rigid-body kernels for the fast path of URDF robots (numba).

The reference path of a URDF robot calls Pinocchio through its Python bindings: about 15 us of
Pinocchio's C++ per control sample, but 100-200 us with the Python around it. The fast path
(:mod:`robotfb.sim.driver`) runs the whole loop as one compiled kernel instead, so it needs the
robot's kinematics and dynamics as code numba can call. This module extracts a Pinocchio model
(after URDF parsing, joint locking, mass scaling and payload, so Pinocchio stays the source of
the model) into flat arrays, and evaluates on them the same quantities the reference path takes
from Pinocchio:

- forward kinematics of the joint frames and the end-effector frame;
- the frame Jacobian in ``LOCAL_WORLD_ALIGNED`` (rows: linear, angular) and ``Jdot(q, v) w``;
- ``M(q)`` by the composite-rigid-body algorithm (armature on the diagonal, as Pinocchio's CRBA);
- ``Vm(q, v) w + G(q)`` by one Newton-Euler pass: Pinocchio's Coriolis matrix has the Christoffel
  form (12), for which ``Vm(q, v) w = Vm(q, w) v`` is the polarisation
  ``[h(v + w) - h(v - w)] / 4`` of the velocity product ``h(v) = Vm(q, v) v``; the pass
  propagates ``v`` and ``w`` together and evaluates that symmetric bilinear form directly;
- forward dynamics ``M^{-1}(tau - Fd v - Vm v - G)`` by a Cholesky solve (Pinocchio's ABA
  computes the same acceleration by another recursion).

Spatial quantities are expressed in the world frame at the world origin (Featherstone's
"fixed-frame" form): motion ``(omega, v_O)``, force ``(n_O, f)``. With them the Newton-Euler
backward pass and the composite inertias need no coordinate transforms. Agreement with Pinocchio
is tested to 1e-12 on every stock robot (tests/test_tree.py).

The family kernel set of :data:`robotfb.kernels.Family` over these kernels (and the task-space
ones: pose error, damped pseudo-inverse) is :mod:`robotfb.robots.tree_family`.

Supported joints: revolute and prismatic about any fixed axis (Pinocchio's RX/RY/RZ,
RevoluteUnaligned, PX/PY/PZ, PrismaticUnaligned), on any kinematic tree. Anything else returns
a reason from :func:`robotfb.robots.urdf.unsupported_model` and the run takes the reference
path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from robotfb.kernels import kernel
from robotfb.robots.base import Array
from robotfb.robots.linalg import cholesky_solve

REVOLUTE, PRISMATIC = 0, 1
TASK_LINEAR, TASK_POSE = 0, 2
_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}
# TF columns
_AX, _RP, _PP, _M, _C, _I, _ARM, _FD = 0, 3, 12, 15, 16, 19, 28, 29
NF = 30


@dataclass(frozen=True)
class Tree:
    """A URDF robot as flat arrays for the compiled kernels.

    Attributes
    ----------
    TI : ndarray of int64, (n + 1, 2)
        Per Pinocchio joint index (0 = the fixed base): parent index, joint type.
    TF : ndarray, (n + 1, 30)
        Per joint: axis (3), placement in the parent joint frame (rotation 9 row-major,
        translation 3, m), link mass (kg), centre of mass (3, m) and rotational inertia about
        it (9, kg m^2) in the joint frame, armature (kg m^2), viscous friction Fd (N m s/rad).
    TG : ndarray, (25,)
        Gravity (3, m/s^2), end-effector frame placement in its joint (rotation 9, translation
        3), orientation R0 at the robot's q0 (9), lambda^2 of the damped pseudo-inverse.
    TK : ndarray of int64, (10,)
        Frame's joint, task kind (0 linear rows, 2 pose), task size m, redundant (0/1), then
        the task rows of the 6-row frame Jacobian.
    """

    TI: Array
    TF: Array
    TG: Array
    TK: Array

    @property
    def n(self) -> int:
        return int(self.TI.shape[0] - 1)

    @property
    def m(self) -> int:
        return int(self.TK[2])


def _joint(kind: str, joint: Any) -> tuple[int, tuple[float, float, float]] | None:
    if kind in ("JointModelRX", "JointModelRY", "JointModelRZ"):
        return REVOLUTE, _AXES[kind[-1]]
    if kind in ("JointModelPX", "JointModelPY", "JointModelPZ"):
        return PRISMATIC, _AXES[kind[-1]]
    if kind == "JointModelRevoluteUnaligned":
        return REVOLUTE, tuple(np.asarray(joint.extract().axis, float))
    if kind == "JointModelPrismaticUnaligned":
        return PRISMATIC, tuple(np.asarray(joint.extract().axis, float))
    return None


def tree_of(robot: Any) -> Tree:
    """Extract a :class:`~robotfb.robots.urdf.UrdfRobot` (one that
    :func:`robotfb.robots.urdf.unsupported_model` accepts)."""
    model = robot.model
    n = model.nv
    TI = np.zeros((n + 1, 2), dtype=np.int64)
    TF = np.zeros((n + 1, NF))
    fd = np.diag(robot.Fd)
    for i in range(1, model.njoints):
        jtype, axis = _joint(model.joints[i].shortname(), model.joints[i])  # type: ignore[misc]
        if model.joints[i].idx_v != i - 1:
            raise ValueError("joints are not numbered in velocity order")
        TI[i] = (model.parents[i], jtype)
        pl = model.jointPlacements[i]
        inertia = model.inertias[i]
        TF[i, _AX : _AX + 3] = axis
        TF[i, _RP : _RP + 9] = np.asarray(pl.rotation).ravel()
        TF[i, _PP : _PP + 3] = pl.translation
        TF[i, _M] = inertia.mass
        TF[i, _C : _C + 3] = inertia.lever
        TF[i, _I : _I + 9] = np.asarray(inertia.inertia).ravel()
        TF[i, _ARM] = model.armature[i - 1]
        TF[i, _FD] = fd[i - 1]
    frame = model.frames[robot.fid]
    TG = np.zeros(25)
    TG[0:3] = model.gravity.linear
    TG[3:12] = np.asarray(frame.placement.rotation).ravel()
    TG[12:15] = frame.placement.translation
    TG[15:24] = np.asarray(robot._Rref).ravel()
    TG[24] = robot.options.damping**2
    TK = np.zeros(10, dtype=np.int64)
    TK[0] = frame.parentJoint
    TK[1] = TASK_POSE if robot.task == "pose" else TASK_LINEAR
    TK[2] = robot.m
    TK[3] = 1 if robot.redundant else 0
    TK[4 : 4 + robot.m] = robot._rows
    return Tree(TI, TF, TG, TK)


# ----------------------------------------------------------------------------------------------
# kinematics


@kernel
def trig(q, CS):
    """``CS[j] = (cos q_j, sin q_j)`` (libm) for :func:`fk`."""
    for j in range(q.size):
        CS[j, 0], CS[j, 1] = math.cos(q[j]), math.sin(q[j])


@kernel
def fk(TI, TF, q, R, p, S, CS):
    """World placements ``(R[i], p[i])`` of the joint frames at ``q`` and their motion
    subspaces ``S[i] = (axis, p x axis)`` (revolute) or ``(0, axis)`` (prismatic), with
    ``CS[j] = (cos q_j, sin q_j)`` given (:func:`trig`, or the integrator's angle addition)."""
    n = q.size
    for i in range(1, n + 1):
        par = TI[i, 0]
        for r in range(3):
            x0, x1, x2 = R[par, r, 0], R[par, r, 1], R[par, r, 2]
            for c in range(3):
                R[i, r, c] = x0 * TF[i, 3 + c] + x1 * TF[i, 6 + c] + x2 * TF[i, 9 + c]
            p[i, r] = p[par, r] + x0 * TF[i, 12] + x1 * TF[i, 13] + x2 * TF[i, 14]
        a0, a1, a2 = TF[i, 0], TF[i, 1], TF[i, 2]
        z0 = R[i, 0, 0] * a0 + R[i, 0, 1] * a1 + R[i, 0, 2] * a2
        z1 = R[i, 1, 0] * a0 + R[i, 1, 1] * a1 + R[i, 1, 2] * a2
        z2 = R[i, 2, 0] * a0 + R[i, 2, 1] * a1 + R[i, 2, 2] * a2
        qi = q[i - 1]
        k = -1  # the axis is e_k (Pinocchio's RX, RY, RZ)
        if a1 == 0.0 and a2 == 0.0 and a0 == 1.0:
            k = 0
        elif a0 == 0.0 and a2 == 0.0 and a1 == 1.0:
            k = 1
        elif a0 == 0.0 and a1 == 0.0 and a2 == 1.0:
            k = 2
        c, s = CS[i - 1, 0], CS[i - 1, 1]
        if TI[i, 1] == 0 and k >= 0:  # R_i = R_par Rp exp(e_k q): columns a, b turn
            ca, cb = (k + 1) % 3, (k + 2) % 3
            for r in range(3):
                ya, yb = R[i, r, ca], R[i, r, cb]
                R[i, r, ca] = c * ya + s * yb
                R[i, r, cb] = c * yb - s * ya
            px, py, pz = p[i, 0], p[i, 1], p[i, 2]
            S[i, 0], S[i, 1], S[i, 2] = z0, z1, z2
            S[i, 3], S[i, 4], S[i, 5] = py * z2 - pz * z1, pz * z0 - px * z2, px * z1 - py * z0
        elif TI[i, 1] == 0:  # revolute: R_i = R_par Rp exp(axis q)
            t = 1.0 - c
            j00, j01, j02 = t * a0 * a0 + c, t * a0 * a1 - s * a2, t * a0 * a2 + s * a1
            j10, j11, j12 = t * a0 * a1 + s * a2, t * a1 * a1 + c, t * a1 * a2 - s * a0
            j20, j21, j22 = t * a0 * a2 - s * a1, t * a1 * a2 + s * a0, t * a2 * a2 + c
            for r in range(3):
                y0, y1, y2 = R[i, r, 0], R[i, r, 1], R[i, r, 2]
                R[i, r, 0] = y0 * j00 + y1 * j10 + y2 * j20
                R[i, r, 1] = y0 * j01 + y1 * j11 + y2 * j21
                R[i, r, 2] = y0 * j02 + y1 * j12 + y2 * j22
            px, py, pz = p[i, 0], p[i, 1], p[i, 2]
            S[i, 0], S[i, 1], S[i, 2] = z0, z1, z2
            S[i, 3], S[i, 4], S[i, 5] = py * z2 - pz * z1, pz * z0 - px * z2, px * z1 - py * z0
        else:  # prismatic: p_i = p_par + R_par (pp + Rp axis q)
            p[i, 0] += z0 * qi
            p[i, 1] += z1 * qi
            p[i, 2] += z2 * qi
            S[i, 0], S[i, 1], S[i, 2] = 0.0, 0.0, 0.0
            S[i, 3], S[i, 4], S[i, 5] = z0, z1, z2


@kernel
def frame_pose(TG, TK, R, p, Re, pe):
    """World placement ``(Re, pe)`` of the end-effector frame (after :func:`fk`)."""
    f = TK[0]
    for r in range(3):
        x0, x1, x2 = R[f, r, 0], R[f, r, 1], R[f, r, 2]
        for c in range(3):
            Re[r, c] = x0 * TG[3 + c] + x1 * TG[6 + c] + x2 * TG[9 + c]
        pe[r] = p[f, r] + x0 * TG[12] + x1 * TG[13] + x2 * TG[14]


@kernel
def frame_jacobian(TI, TK, S, pe, J6):
    """The frame Jacobian in LOCAL_WORLD_ALIGNED, rows (linear, angular), into ``J6`` (6, n)."""
    J6[:, :] = 0.0
    j = TK[0]
    while j > 0:
        w0, w1, w2 = S[j, 0], S[j, 1], S[j, 2]
        J6[0, j - 1] = S[j, 3] + w1 * pe[2] - w2 * pe[1]
        J6[1, j - 1] = S[j, 4] + w2 * pe[0] - w0 * pe[2]
        J6[2, j - 1] = S[j, 5] + w0 * pe[1] - w1 * pe[0]
        J6[3, j - 1], J6[4, j - 1], J6[5, j - 1] = w0, w1, w2
        j = TI[j, 0]


@kernel
def velocities(TI, S, v, V):
    """Spatial velocities ``V[i]`` (world frame, at the origin) of every body for ``q' = v``."""
    for i in range(1, v.size + 1):
        par = TI[i, 0]
        for r in range(6):
            V[i, r] = V[par, r] + S[i, r] * v[i - 1]


@kernel
def jdot_times(TI, TK, S, V, pe, w, out):
    """``Jdot(q, v) w`` (6 rows, linear then angular) with ``V`` from :func:`velocities` at
    ``v``: column j of J changes as ``dS_j/dt = V_j x S_j`` and with the frame origin's
    velocity."""
    f = TK[0]
    o0, o1, o2 = V[f, 0], V[f, 1], V[f, 2]
    # velocity of the frame origin: v_O + omega x pe
    e0 = V[f, 3] + o1 * pe[2] - o2 * pe[1]
    e1 = V[f, 4] + o2 * pe[0] - o0 * pe[2]
    e2 = V[f, 5] + o0 * pe[1] - o1 * pe[0]
    c0 = c1 = c2 = c3 = c4 = c5 = 0.0  # sum_j w_j (V_j x S_j)
    s0 = s1 = s2 = 0.0  # sum_j w_j axis_j
    j = f
    while j > 0:
        wj = w[j - 1]
        a0, a1, a2 = V[j, 0], V[j, 1], V[j, 2]
        u0, u1, u2 = V[j, 3], V[j, 4], V[j, 5]
        g0, g1, g2 = S[j, 0], S[j, 1], S[j, 2]
        h0, h1, h2 = S[j, 3], S[j, 4], S[j, 5]
        c0 += wj * (a1 * g2 - a2 * g1)
        c1 += wj * (a2 * g0 - a0 * g2)
        c2 += wj * (a0 * g1 - a1 * g0)
        c3 += wj * (a1 * h2 - a2 * h1 + u1 * g2 - u2 * g1)
        c4 += wj * (a2 * h0 - a0 * h2 + u2 * g0 - u0 * g2)
        c5 += wj * (a0 * h1 - a1 * h0 + u0 * g1 - u1 * g0)
        s0 += wj * g0
        s1 += wj * g1
        s2 += wj * g2
        j = TI[j, 0]
    out[0] = c3 + c1 * pe[2] - c2 * pe[1] + s1 * e2 - s2 * e1
    out[1] = c4 + c2 * pe[0] - c0 * pe[2] + s2 * e0 - s0 * e2
    out[2] = c5 + c0 * pe[1] - c1 * pe[0] + s0 * e1 - s1 * e0
    out[3], out[4], out[5] = c0, c1, c2


# ----------------------------------------------------------------------------------------------
# dynamics


@kernel
def inertias(TF, R, p, IC):
    """Spatial inertias of the links in the world frame about the origin, ``IC[i] = (m,
    m c (3), I_O (6: xx yy zz xy xz yz))``."""
    n = IC.shape[0] - 1
    for i in range(1, n + 1):  # (each entry read once: numba's code grows with every index)
        r00, r01, r02 = R[i, 0, 0], R[i, 0, 1], R[i, 0, 2]
        r10, r11, r12 = R[i, 1, 0], R[i, 1, 1], R[i, 1, 2]
        r20, r21, r22 = R[i, 2, 0], R[i, 2, 1], R[i, 2, 2]
        m = TF[i, 15]
        cl0, cl1, cl2 = TF[i, 16], TF[i, 17], TF[i, 18]
        i00, i01, i02 = TF[i, 19], TF[i, 20], TF[i, 21]
        i10, i11, i12 = TF[i, 22], TF[i, 23], TF[i, 24]
        i20, i21, i22 = TF[i, 25], TF[i, 26], TF[i, 27]
        c0 = p[i, 0] + r00 * cl0 + r01 * cl1 + r02 * cl2
        c1 = p[i, 1] + r10 * cl0 + r11 * cl1 + r12 * cl2
        c2 = p[i, 2] + r20 * cl0 + r21 * cl1 + r22 * cl2
        # B = R Ic; Iw = B R^T (symmetric: six entries)
        b00 = r00 * i00 + r01 * i10 + r02 * i20
        b01 = r00 * i01 + r01 * i11 + r02 * i21
        b02 = r00 * i02 + r01 * i12 + r02 * i22
        b10 = r10 * i00 + r11 * i10 + r12 * i20
        b11 = r10 * i01 + r11 * i11 + r12 * i21
        b12 = r10 * i02 + r11 * i12 + r12 * i22
        b20 = r20 * i00 + r21 * i10 + r22 * i20
        b21 = r20 * i01 + r21 * i11 + r22 * i21
        b22 = r20 * i02 + r21 * i12 + r22 * i22
        ixx = b00 * r00 + b01 * r01 + b02 * r02
        iyy = b10 * r10 + b11 * r11 + b12 * r12
        izz = b20 * r20 + b21 * r21 + b22 * r22
        ixy = b00 * r10 + b01 * r11 + b02 * r12
        ixz = b00 * r20 + b01 * r21 + b02 * r22
        iyz = b10 * r20 + b11 * r21 + b12 * r22
        # about the origin: I_O = Iw + m ((c.c) I - c c^T)
        cc = c0 * c0 + c1 * c1 + c2 * c2
        IC[i, 0] = m
        IC[i, 1], IC[i, 2], IC[i, 3] = m * c0, m * c1, m * c2
        IC[i, 4] = ixx + m * (cc - c0 * c0)
        IC[i, 5] = iyy + m * (cc - c1 * c1)
        IC[i, 6] = izz + m * (cc - c2 * c2)
        IC[i, 7] = ixy - m * c0 * c1
        IC[i, 8] = ixz - m * c0 * c2
        IC[i, 9] = iyz - m * c1 * c2


@kernel
def composite(TI, IC, CC):
    """Composite inertias of the subtrees (CRBA) into ``CC``, from the link inertias ``IC``
    (:func:`inertias`): in the world frame they are plain sums."""
    n = IC.shape[0] - 1
    for i in range(n + 1):  # (a loop: the driver runs without numba's allocator)
        for r in range(10):
            CC[i, r] = IC[i, r]
    for i in range(n, 0, -1):
        par = TI[i, 0]
        if par > 0:
            for r in range(10):
                CC[par, r] += CC[i, r]


@kernel
def _apply(IC, i, w0, w1, w2, u0, u1, u2):
    """Momentum ``I (omega, v_O) = (I_O omega + h x v, m v + omega x h)`` of ``IC[i]``."""
    m, h0, h1, h2 = IC[i, 0], IC[i, 1], IC[i, 2], IC[i, 3]
    ixx, iyy, izz, ixy, ixz, iyz = IC[i, 4], IC[i, 5], IC[i, 6], IC[i, 7], IC[i, 8], IC[i, 9]
    n0 = ixx * w0 + ixy * w1 + ixz * w2 + h1 * u2 - h2 * u1
    n1 = ixy * w0 + iyy * w1 + iyz * w2 + h2 * u0 - h0 * u2
    n2 = ixz * w0 + iyz * w1 + izz * w2 + h0 * u1 - h1 * u0
    f0 = m * u0 + w1 * h2 - w2 * h1
    f1 = m * u1 + w2 * h0 - w0 * h2
    f2 = m * u2 + w0 * h1 - w1 * h0
    return n0, n1, n2, f0, f1, f2


@kernel
def crba(TI, TF, S, CC, M):
    """``M(q)`` (full, symmetric) from the composite inertias ``CC`` (:func:`composite`)."""
    n = M.shape[0]
    M[:, :] = 0.0
    for i in range(1, n + 1):
        n0, n1, n2, f0, f1, f2 = _apply(CC, i, S[i, 0], S[i, 1], S[i, 2], S[i, 3], S[i, 4],
                                        S[i, 5])  # fmt: skip
        j = i
        while j > 0:
            val = (S[j, 0] * n0 + S[j, 1] * n1 + S[j, 2] * n2
                   + S[j, 3] * f0 + S[j, 4] * f1 + S[j, 5] * f2)  # fmt: skip
            M[i - 1, j - 1] = val
            M[j - 1, i - 1] = val
            j = TI[j, 0]
        M[i - 1, i - 1] += TF[i, 28]


@kernel
def backward(TI, S, F, out):
    """The Newton-Euler backward pass: joint forces ``out[i - 1] = S_i . F_i`` with the link
    forces ``F`` accumulated into their parents (``F`` is overwritten)."""
    for i in range(out.size, 0, -1):
        out[i - 1] = (S[i, 0] * F[i, 0] + S[i, 1] * F[i, 1] + S[i, 2] * F[i, 2]
                      + S[i, 3] * F[i, 3] + S[i, 4] * F[i, 4] + S[i, 5] * F[i, 5])  # fmt: skip
        par = TI[i, 0]
        if par > 0:
            for r in range(6):
                F[par, r] += F[i, r]


@kernel
def bilinear_rnea(TI, TG, S, IC, v, w, gravity, out, V, W, A, F):
    """``Vm(q, v) w + G(q)`` (``gravity`` true) or ``Vm(q, v) w`` by one Newton-Euler pass with
    link (not composite) inertias ``IC`` (the polarisation of the module docstring); for
    ``w = v``, :func:`rnea` does half the work."""
    n = v.size
    for r in range(6):
        V[0, r] = 0.0
        W[0, r] = 0.0
        A[0, r] = 0.0
    if gravity:
        A[0, 3], A[0, 4], A[0, 5] = -TG[0], -TG[1], -TG[2]
    for i in range(1, n + 1):
        par = TI[i, 0]
        vi, wi = v[i - 1], w[i - 1]
        for r in range(6):
            V[i, r] = V[par, r] + S[i, r] * vi
            W[i, r] = W[par, r] + S[i, r] * wi
        g0, g1, g2, h0, h1, h2 = S[i, 0], S[i, 1], S[i, 2], S[i, 3], S[i, 4], S[i, 5]
        # A_i = A_par + (wi V_i x S_i + vi W_i x S_i) / 2
        a0, a1, a2, u0, u1, u2 = V[i, 0], V[i, 1], V[i, 2], V[i, 3], V[i, 4], V[i, 5]
        b0, b1, b2, y0, y1, y2 = W[i, 0], W[i, 1], W[i, 2], W[i, 3], W[i, 4], W[i, 5]
        hw, hv = 0.5 * wi, 0.5 * vi
        A[i, 0] = A[par, 0] + hw * (a1 * g2 - a2 * g1) + hv * (b1 * g2 - b2 * g1)
        A[i, 1] = A[par, 1] + hw * (a2 * g0 - a0 * g2) + hv * (b2 * g0 - b0 * g2)
        A[i, 2] = A[par, 2] + hw * (a0 * g1 - a1 * g0) + hv * (b0 * g1 - b1 * g0)
        A[i, 3] = (A[par, 3] + hw * (a1 * h2 - a2 * h1 + u1 * g2 - u2 * g1)
                   + hv * (b1 * h2 - b2 * h1 + y1 * g2 - y2 * g1))  # fmt: skip
        A[i, 4] = (A[par, 4] + hw * (a2 * h0 - a0 * h2 + u2 * g0 - u0 * g2)
                   + hv * (b2 * h0 - b0 * h2 + y2 * g0 - y0 * g2))  # fmt: skip
        A[i, 5] = (A[par, 5] + hw * (a0 * h1 - a1 * h0 + u0 * g1 - u1 * g0)
                   + hv * (b0 * h1 - b1 * h0 + y0 * g1 - y1 * g0))  # fmt: skip
        # F_i = I A_i + (V x* I W + W x* I V) / 2,  (om, u) x* (nn, f) = (om x nn + u x f, om x f)
        n0, n1, n2, f0, f1, f2 = _apply(IC, i, A[i, 0], A[i, 1], A[i, 2], A[i, 3], A[i, 4],
                                        A[i, 5])  # fmt: skip
        m0, m1, m2, k0, k1, k2 = _apply(IC, i, b0, b1, b2, y0, y1, y2)  # I W
        p0, p1, p2, l0, l1, l2 = _apply(IC, i, a0, a1, a2, u0, u1, u2)  # I V
        F[i, 0] = n0 + 0.5 * (a1 * m2 - a2 * m1 + u1 * k2 - u2 * k1
                              + b1 * p2 - b2 * p1 + y1 * l2 - y2 * l1)  # fmt: skip
        F[i, 1] = n1 + 0.5 * (a2 * m0 - a0 * m2 + u2 * k0 - u0 * k2
                              + b2 * p0 - b0 * p2 + y2 * l0 - y0 * l2)  # fmt: skip
        F[i, 2] = n2 + 0.5 * (a0 * m1 - a1 * m0 + u0 * k1 - u1 * k0
                              + b0 * p1 - b1 * p0 + y0 * l1 - y1 * l0)  # fmt: skip
        F[i, 3] = f0 + 0.5 * (a1 * k2 - a2 * k1 + b1 * l2 - b2 * l1)
        F[i, 4] = f1 + 0.5 * (a2 * k0 - a0 * k2 + b2 * l0 - b0 * l2)
        F[i, 5] = f2 + 0.5 * (a0 * k1 - a1 * k0 + b0 * l1 - b1 * l0)
    backward(TI, S, F, out)


@kernel
def rnea(TI, TG, S, IC, v, gravity, out, V, A, F):
    """``Vm(q, v) v + G(q)`` (``gravity`` true) or ``Vm(q, v) v``: the plain Newton-Euler pass
    of the velocity product (``A_i = A_par + v_i V_i x S_i``, ``F_i = I A_i + V_i x* I V_i``),
    :func:`bilinear_rnea` at ``w = v`` with the two halves of the polarisation merged (equal
    up to rounding, half the work)."""
    n = v.size
    for r in range(6):
        V[0, r] = 0.0
        A[0, r] = 0.0
    if gravity:
        A[0, 3], A[0, 4], A[0, 5] = -TG[0], -TG[1], -TG[2]
    for i in range(1, n + 1):
        par = TI[i, 0]
        vi = v[i - 1]
        for r in range(6):
            V[i, r] = V[par, r] + S[i, r] * vi
        g0, g1, g2, h0, h1, h2 = S[i, 0], S[i, 1], S[i, 2], S[i, 3], S[i, 4], S[i, 5]
        a0, a1, a2, u0, u1, u2 = V[i, 0], V[i, 1], V[i, 2], V[i, 3], V[i, 4], V[i, 5]
        A[i, 0] = A[par, 0] + vi * (a1 * g2 - a2 * g1)
        A[i, 1] = A[par, 1] + vi * (a2 * g0 - a0 * g2)
        A[i, 2] = A[par, 2] + vi * (a0 * g1 - a1 * g0)
        A[i, 3] = A[par, 3] + vi * (a1 * h2 - a2 * h1 + u1 * g2 - u2 * g1)
        A[i, 4] = A[par, 4] + vi * (a2 * h0 - a0 * h2 + u2 * g0 - u0 * g2)
        A[i, 5] = A[par, 5] + vi * (a0 * h1 - a1 * h0 + u0 * g1 - u1 * g0)
        n0, n1, n2, f0, f1, f2 = _apply(IC, i, A[i, 0], A[i, 1], A[i, 2], A[i, 3], A[i, 4],
                                        A[i, 5])  # fmt: skip
        p0, p1, p2, l0, l1, l2 = _apply(IC, i, a0, a1, a2, u0, u1, u2)  # I V
        F[i, 0] = n0 + a1 * p2 - a2 * p1 + u1 * l2 - u2 * l1
        F[i, 1] = n1 + a2 * p0 - a0 * p2 + u2 * l0 - u0 * l2
        F[i, 2] = n2 + a0 * p1 - a1 * p0 + u0 * l1 - u1 * l0
        F[i, 3] = f0 + a1 * l2 - a2 * l1
        F[i, 4] = f1 + a2 * l0 - a0 * l2
        F[i, 5] = f2 + a0 * l1 - a1 * l0
    backward(TI, S, F, out)


@kernel
def forward_dynamics(TI, TF, TG, q, v, tau, qdd, R, p, S, IC, CC, V, A, F, M, b, CS):
    """``q'' = M^{-1}(tau - Fd v - Vm(q, v) v - G(q))`` of (12) (what Pinocchio's ABA gives);
    False when M is not positive definite. ``CS`` (n, 2) is scratch for :func:`trig`."""
    trig(q, CS)
    fk(TI, TF, q, R, p, S, CS)
    inertias(TF, R, p, IC)
    composite(TI, IC, CC)
    return forward_dynamics_at(TI, TF, TG, v, tau, qdd, S, IC, CC, V, A, F, M, b, False)


@kernel
def forward_dynamics_at(TI, TF, TG, v, tau, qdd, S, IC, CC, V, A, F, M, b, have_m):
    """:func:`forward_dynamics` with ``S`` (:func:`fk`), the link inertias ``IC`` and their
    composites ``CC`` already computed at ``q`` (and ``M`` = M(q) when ``have_m``); ``M`` is
    overwritten by its Cholesky factor."""
    n = v.size
    rnea(TI, TG, S, IC, v, True, b, V, A, F)
    for i in range(n):
        b[i] = tau[i] - TF[i + 1, 29] * v[i] - b[i]
    if not have_m:
        crba(TI, TF, S, CC, M)
    return cholesky_solve(M, b, qdd)
