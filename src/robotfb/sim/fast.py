"""The compiled fast path of the sampled closed loop (numba), for planar2 and URDF robots with
every built-in observer.

It runs the same loop as :func:`robotfb.sim.simulate.run` (same sensing, observer, controller
(37), plant integration, stop rules and recording), compiled once by numba (``cache=True``: the
machine code is kept in ``__pycache__`` and reused by later processes). Two loops:

- :func:`_loop`: the planar 2-link model (60)-(63) in closed form; sin/cos are evaluated once
  per sample, and the RK4 stages rotate them by their small offsets (angle addition, within an
  ulp of libm; tested), so the loop is not bound by 22 libm calls a step;
- :func:`_loop_tree`: any URDF robot of :class:`robotfb.robots.urdf.UrdfRobot` (revolute and
  prismatic joints, any task mode), on the rigid-body kernels of :mod:`robotfb.robots.tree`
  evaluated on arrays extracted from its Pinocchio model.

The observers are scalar kernels shared by both. The trajectory is evaluated on the whole sample
grid beforehand (as the reference loop does) and the sensor noise is drawn from the same seeded
numpy generator in the same order, so both paths see identical inputs.

A run uses it when ``[simulation] engine`` is ``auto`` (default) or ``fast`` and
:func:`unsupported` finds nothing against it; anything else (plugin robots and observers written
in Python) runs on the reference loop. Kernels release the GIL, so
:func:`robotfb.sim.batch.simulate_batch` runs several on threads, one per core.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
from numba import njit

from robotfb.robots import tree
from robotfb.robots.base import Array
from robotfb.sim.build import Setup
from robotfb.sim.result import SimResult

# observer kinds
MF_IMPLICIT, MF_EULER, MF_ZOH, HIGH_GAIN, DIRTY, LEVANT, KALMAN, EXACT = range(8)
_MF_MODES = {"implicit": MF_IMPLICIT, "euler": MF_EULER, "zoh": MF_ZOH}
# stop codes
(
    OK,
    SINGULAR,
    NONFINITE_TAU,
    NONFINITE_PLANT,
    NONFINITE_OBS,
    DQ_BOUND,
    Q_BOUND,
    OBS_BOUND,
) = range(8)
# their rules in robotfb.sim.simulate.stop_cause
_RULES = {
    SINGULAR: "singular",
    NONFINITE_TAU: "tau",
    NONFINITE_PLANT: "plant",
    NONFINITE_OBS: "observer",
    DQ_BOUND: "dq",
    Q_BOUND: "q",
    OBS_BOUND: "observer_bound",
}


# ----------------------------------------------------------------------------------------------
# planar2, (60)-(63) corrected; P = [l1, l2, p1, p2, p3, p4, p5, p6, p7]


@njit(cache=True, inline="always", error_model="numpy")
def _kin(P, c1, s1, c12, s12):
    """x (1) and J (3) from ``cos q1, sin q1, cos(q1 + q2), sin(q1 + q2)``."""
    l1, l2 = P[0], P[1]
    x0 = l1 * c1 + l2 * c12
    x1 = l1 * s1 + l2 * s12
    return x0, x1, -l1 * s1 - l2 * s12, -l2 * s12, l1 * c1 + l2 * c12, l2 * c12


@njit(cache=True, inline="always", error_model="numpy")
def _kin_q(P, q0, q1):
    """x (1) and J (3) at ``q``."""
    return _kin(P, math.cos(q0), math.sin(q0), math.cos(q0 + q1), math.sin(q0 + q1))


@njit(cache=True, inline="always", error_model="numpy")
def _jdot(P, c1, s1, c12, s12, v0, v1):
    """Jdot(q, v) from the same trigonometric terms as :func:`_kin`."""
    l1, l2 = P[0], P[1]
    w1, w12 = v0, v0 + v1
    return (
        -l1 * c1 * w1 - l2 * c12 * w12,
        -l2 * c12 * w12,
        -l1 * s1 * w1 - l2 * s12 * w12,
        -l2 * s12 * w12,
    )


@njit(cache=True, inline="always", error_model="numpy")
def _fd_trig(P, c1, c2, s2, c12, v0, v1, t0, t1):
    """q'' of (12), the same arithmetic as Planar2.forward_dynamics, from ``cos q1``,
    ``cos q2``, ``sin q2`` and ``cos(q1 + q2)``."""
    p1, p2, p3, p4, p5 = P[2], P[3], P[4], P[5], P[6]
    k = p1 * s2
    h1 = -k * v1 * v0 - k * (v0 + v1) * v1 + p4 * c1 + p5 * c12 + P[7] * v0
    h2 = k * v0 * v0 + p5 * c12 + P[8] * v1
    a, b, d = p2 + p3 + 2 * p1 * c2, p2 + p1 * c2, p2
    det = a * d - b * b
    r1, r2 = t0 - h1, t1 - h2
    return (d * r1 - b * r2) / det, (a * r2 - b * r1) / det


@njit(cache=True, inline="always", error_model="numpy")
def _fd(P, q0, q1, v0, v1, t0, t1):
    """q'' of (12) at ``(q, q', tau)``."""
    return _fd_trig(P, math.cos(q0), math.cos(q1), math.sin(q1), math.cos(q0 + q1), v0, v1, t0,
                    t1)  # fmt: skip


@njit(cache=True, inline="always", error_model="numpy")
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


@njit(cache=True, inline="always", error_model="numpy")
def _fd_at(P, q, tr, d0, d1, v0, v1, t0, t1):
    """q'' of (12) at ``q + (d0, d1)``, its trigonometric terms rotated from ``tr = (cos q1,
    sin q1, cos q2, sin q2)``."""
    c1, s1 = _rotate(q[0], tr[0], tr[1], d0)
    c2, s2 = _rotate(q[1], tr[2], tr[3], d1)
    return _fd_trig(P, c1, c2, s2, c1 * c2 - s1 * s2, v0, v1, t0, t1)


@njit(cache=True, inline="always", error_model="numpy")
def _rk4(P, q, v, tau, h, tr):
    """One RK4 step; ``tr`` holds the trigonometric terms at ``q`` (see :func:`_fd_at`): the
    controller's when the reading is exact, and the stages rotate them by their offsets, so a
    step evaluates no sin/cos of its own (against 16 for four independent stages)."""
    a10, a11 = _fd_at(P, q, tr, 0.0, 0.0, v[0], v[1], tau[0], tau[1])
    v20, v21 = v[0] + 0.5 * h * a10, v[1] + 0.5 * h * a11
    a20, a21 = _fd_at(P, q, tr, 0.5 * h * v[0], 0.5 * h * v[1], v20, v21, tau[0], tau[1])
    v30, v31 = v[0] + 0.5 * h * a20, v[1] + 0.5 * h * a21
    a30, a31 = _fd_at(P, q, tr, 0.5 * h * v20, 0.5 * h * v21, v30, v31, tau[0], tau[1])
    v40, v41 = v[0] + h * a30, v[1] + h * a31
    a40, a41 = _fd_at(P, q, tr, h * v30, h * v31, v40, v41, tau[0], tau[1])
    q0n = q[0] + (h / 6.0) * (v[0] + 2.0 * v20 + 2.0 * v30 + v40)
    q1n = q[1] + (h / 6.0) * (v[1] + 2.0 * v21 + 2.0 * v31 + v41)
    v[0] = v[0] + (h / 6.0) * (a10 + 2.0 * a20 + 2.0 * a30 + a40)
    v[1] = v[1] + (h / 6.0) * (a11 + 2.0 * a21 + 2.0 * a31 + a41)
    q[0], q[1] = q0n, q1n


@njit(cache=True, inline="always", error_model="numpy")
def _euler(P, q, v, tau, h):
    a0, a1 = _fd(P, q[0], q[1], v[0], v[1], tau[0], tau[1])
    v[0] = v[0] + h * a0
    v[1] = v[1] + h * a1
    q[0] = q[0] + h * v[0]
    q[1] = q[1] + h * v[1]


@njit(cache=True, inline="always", error_model="numpy")
def _solve2(J00, J01, J10, J11, b0, b1):
    det = J00 * J11 - J01 * J10
    return (J11 * b0 - J01 * b1) / det, (J00 * b1 - J10 * b0) / det


@njit(cache=True, inline="always", error_model="numpy")
def _svd2(a, b, c, d):
    """Singular values (largest, smallest) of [[a, b], [c, d]] in closed form."""
    s1 = a * a + b * b + c * c + d * d
    det = abs(a * d - b * c)
    disc = math.sqrt(max(s1 * s1 - 4.0 * det * det, 0.0))
    big = math.sqrt(0.5 * (s1 + disc))
    small = det / big if big > 0 else 0.0
    return big, small


# ----------------------------------------------------------------------------------------------
# observers: state updated in place, estimates written to qh, qhd


@njit(cache=True, inline="always", error_model="numpy")
def _observer(kind, OP, st, qm, w, dq_true, acc_model, qh, qhd, work):
    """One observer sample; ``work`` is scratch space of at least 4 n + 3 floats.

    ``acc_model`` is the model's acceleration at ``(qm, vh)`` under the previous torque, read by
    the model-based high-gain observer only (the loops compute it when it is needed)."""
    n = qm.size
    dt = OP[0]
    if kind == MF_IMPLICIT or kind == MF_EULER or kind == MF_ZOH:
        # OP = [dt, Ko1(n), Ko2+1(n), Ko3(n), Kc(n), pred(n), Ad(4n^2), Bd(4n^2)]
        dt2 = dt * dt
        for i in range(n):
            ko1, ko2p1, ko3, kc = OP[1 + i], OP[1 + n + i], OP[1 + 2 * n + i], OP[1 + 3 * n + i]
            qt = qm[i] - st[i]
            qh[i] = st[i]
            qhd[i] = st[n + i] + ko1 * qt + kc * qm[i]
            if kind == MF_IMPLICIT:
                sg = OP[1 + 4 * n + i] * qt / (dt2 * ko3)
                sg = min(max(sg, -1.0), 1.0)
                acc = ko2p1 * qt + ko3 * sg
                y_next = st[n + i] + dt * (acc - kc * w[i])
                st[i] = st[i] + dt * qhd[i] + dt2 * acc
                st[n + i] = y_next
            else:
                sgn = 1.0 if qt > 0 else (-1.0 if qt < 0 else 0.0)
                work[i] = (ko1 + kc) * qm[i]  # the input f of the discrete system
                work[n + i] = ko2p1 * qm[i] + ko3 * sgn - kc * w[i]
        if kind != MF_IMPLICIT:
            m = 2 * n
            base = 1 + 5 * n
            for r in range(m):
                acc_r = 0.0
                for c in range(m):
                    acc_r += OP[base + r * m + c] * st[c]
                for c in range(m):
                    acc_r += OP[base + m * m + r * m + c] * work[c]
                work[m + r] = acc_r
            for r in range(m):
                st[r] = work[m + r]
    elif kind == HIGH_GAIN:
        # OP = [dt, k1, k2, model_based]
        k1, k2 = OP[1], OP[2]
        for i in range(n):
            qt = qm[i] - st[i]
            qh[i] = st[i]
            qhd[i] = st[n + i]
            acc = k2 * qt
            if OP[3] > 0:
                acc = acc + acc_model[i]
            st[i] = st[i] + dt * (st[n + i] + k1 * qt)
            st[n + i] = st[n + i] + dt * acc
    elif kind == DIRTY:
        a = OP[1]
        for i in range(n):
            v_new = a * st[n + i] + (1.0 - a) * (qm[i] - st[i]) / dt
            st[i] = qm[i]
            st[n + i] = v_new
            qh[i] = qm[i]
            qhd[i] = v_new
    elif kind == LEVANT:
        k1, k2 = OP[1], OP[2]
        thr = dt * dt * k2
        for i in range(n):
            z0, z1 = st[i], st[n + i]
            wv = z0 + dt * z1 - qm[i]
            aw = abs(wv)
            if aw <= thr:
                s = 0.0
                sg = wv / thr
            else:
                root = 0.5 * (-dt * k1 + math.sqrt((dt * k1) ** 2 + 4.0 * max(aw - thr, 0.0)))
                sw = 1.0 if wv > 0 else -1.0
                s = sw * root**2
                sg = sw
            z0n = qm[i] + s
            z1n = z1 - dt * k2 * sg
            st[i] = z0n
            st[n + i] = z1n
            qh[i] = z0n
            qhd[i] = z1n
    elif kind == KALMAN:
        # OP = [dt, m, F (m*m), K (m)]; state (m, n) row-major
        m = int(OP[1])
        for i in range(n):
            for r in range(m):
                acc_r = 0.0
                for c in range(m):
                    acc_r += OP[2 + r * m + c] * st[c * n + i]
                work[r] = acc_r  # the prediction
            innov = qm[i] - work[0]
            for r in range(m):
                st[r * n + i] = work[r] + OP[2 + m * m + r] * innov
            qh[i] = st[i]
            qhd[i] = st[n + i]
    else:  # EXACT
        for i in range(n):
            qh[i] = qm[i]
            qhd[i] = dq_true[i]


# ----------------------------------------------------------------------------------------------
# shared by the loops


@njit(cache=True, inline="always", error_model="numpy")
def _sense(k, q, noise, use_noise, delta, delay, line, qm):
    """The reading of sample ``k`` into ``qm``, as :class:`robotfb.sim.sensing.Sensor` makes it:
    noise, quantization, then the delay line."""
    n = q.size
    for i in range(n):
        m = q[i]
        if use_noise:
            m = m + noise[k, i]
        if delta > 0:
            m = delta * np.round(m / delta)
        qm[i] = m
    if delay > 0:
        if k == 0:
            for d in range(delay + 1):
                for i in range(n):
                    line[d, i] = qm[i]
        else:
            for d in range(delay):
                for i in range(n):
                    line[d, i] = line[d + 1, i]
            for i in range(n):
                line[delay, i] = qm[i]
        for i in range(n):
            qm[i] = line[0, i]


@njit(cache=True, inline="always", error_model="numpy")
def _check_state(q, v, st, bound, info):
    """The stop rules after a plant step (order as in the reference loop); OK or a stop code."""
    for i in range(q.size):
        if not (math.isfinite(q[i]) and math.isfinite(v[i])):
            return NONFINITE_PLANT
    peak = 0.0
    for i in range(st.size):
        if not math.isfinite(st[i]):
            return NONFINITE_OBS
        peak = max(peak, abs(st[i]))
    vmax = 0.0
    qmax = 0.0
    for i in range(q.size):
        vmax = max(vmax, abs(v[i]))
        qmax = max(qmax, abs(q[i]))
    if vmax > bound:
        return DQ_BOUND
    if qmax > bound:
        return Q_BOUND
    if peak > bound:
        info[0] = peak
        return OBS_BOUND
    return OK


@njit(cache=True, inline="always", error_model="numpy")
def _finish(info, code, stop_k, q, v, tau):
    n = q.size
    info[2] = code
    info[3] = stop_k
    for i in range(n):
        info[4 + i] = q[i]
        info[4 + n + i] = v[i]
        info[4 + 2 * n + i] = tau[i]


@njit(cache=True, inline="always", error_model="numpy")
def _loop_state(q0, dq0, delay):
    """The loop's state and scratch: q, q', tau, qh, qh', w, the delay line, the reading, the
    observer's scratch and the model-based observer's acceleration."""
    n = q0.size
    return (q0.copy(), dq0.copy(), np.zeros(n), np.empty(n), np.empty(n), np.empty(n),
            np.empty((delay + 1, n)), np.empty(n), np.empty(4 * n + 3), np.zeros(n))  # fmt: skip


# ----------------------------------------------------------------------------------------------
# the loop


@njit(cache=True, nogil=True, error_model="numpy")
def _loop(
    n_steps, dt, sub, integ, every,
    PP, MP, XD, XD1, XD2, alpha, Kc,
    kind, OP, st,
    noise, use_noise, delta, delay, tlim, use_lim,
    bound, max_cond, q0, dq0,
    T, Q, DQ, QH, DQH, X, XDR, E, TAU, info,
):  # fmt: skip
    n = 2
    q, v, tau, qh, qhd, w, line, qm, work, acc = _loop_state(q0, dq0, delay)
    tr = np.empty(4)
    h = dt / sub
    j = 0
    code = OK
    stop_k = -1
    for k in range(n_steps + 1):
        t = k * dt
        _sense(k, q, noise, use_noise, delta, delay, line, qm)
        m0, m1 = qm[0], qm[1]
        # the trigonometric terms at the reading, for the kinematics, Jdot, the controller's
        # model and (exact reading) the first RK4 stage
        c1, s1, c2, s2 = math.cos(m0), math.sin(m0), math.cos(m1), math.sin(m1)
        c12, s12 = math.cos(m0 + m1), math.sin(m0 + m1)
        # task context (the model's kinematics at the reading)
        x0, x1, J00, J01, J10, J11 = _kin(MP, c1, s1, c12, s12)
        big, small = _svd2(J00, J01, J10, J11)
        if small <= big / max_cond:
            code = SINGULAR
            stop_k = k
            info[0] = big / small if small > 0 else np.inf
            info[1] = small
            break
        e0, e1 = XD[k, 0] - x0, XD[k, 1] - x1
        w[0], w[1] = _solve2(J00, J01, J10, J11, XD1[k, 0] + alpha * e0, XD1[k, 1] + alpha * e1)
        if kind == HIGH_GAIN and OP[3] > 0:
            acc[0], acc[1] = _fd(MP, m0, m1, st[n], st[n + 1], tau[0], tau[1])
        _observer(kind, OP, st, qm, w, v, acc, qh, qhd, work)
        # controller (37) with Omega1 (32)
        p1, p2, p3 = MP[2], MP[3], MP[4]
        M00, M01, M11 = p2 + p3 + 2 * p1 * c2, p2 + p1 * c2, p2
        Jd00, Jd01, Jd10, Jd11 = _jdot(MP, c1, s1, c12, s12, qhd[0], qhd[1])
        b0 = XD2[k, 0] + alpha * XD1[k, 0] - (Jd00 * w[0] + Jd01 * w[1])
        b1 = XD2[k, 1] + alpha * XD1[k, 1] - (Jd10 * w[0] + Jd11 * w[1])
        a0, a1 = _solve2(J00, J01, J10, J11, b0, b1)
        u0, u1 = a0 - alpha * qhd[0], a1 - alpha * qhd[1]
        kk = p1 * s2
        V00, V01, V10 = -kk * qhd[1], -kk * (qhd[0] + qhd[1]), kk * qhd[0]
        G0, G1 = MP[5] * c1 + MP[6] * c12, MP[6] * c12
        om0 = (M00 * u0 + M01 * u1) + (V00 * w[0] + V01 * w[1]) + MP[7] * qhd[0] + G0
        om1 = (M01 * u0 + M11 * u1) + (V10 * w[0] + 0.0 * w[1]) + MP[8] * qhd[1] + G1
        qt0, qt1 = m0 - qh[0], m1 - qh[1]
        tau[0] = om0 + Kc[0] * (w[0] - qhd[0] + alpha * qt0) + (J00 * e0 + J10 * e1)
        tau[1] = om1 + Kc[1] * (w[1] - qhd[1] + alpha * qt1) + (J01 * e0 + J11 * e1)
        if use_lim:
            for i in range(n):
                tau[i] = min(max(tau[i], -tlim[i]), tlim[i])
        if k % every == 0:
            T[j] = t
            xt0, xt1 = x0, x1
            if use_noise or delta > 0 or delay > 0:
                xt0, xt1, _, _, _, _ = _kin_q(PP, q[0], q[1])
            for i in range(n):
                Q[j, i], DQ[j, i], QH[j, i] = q[i], v[i], qh[i]
                DQH[j, i], TAU[j, i] = qhd[i], tau[i]
                XDR[j, i] = XD[k, i]
            X[j, 0], X[j, 1] = xt0, xt1
            E[j, 0], E[j, 1] = XD[k, 0] - xt0, XD[k, 1] - xt1
            j += 1
        if not (math.isfinite(tau[0]) and math.isfinite(tau[1])):
            code = NONFINITE_TAU
            stop_k = k
            break
        if k == n_steps:
            break
        for i_sub in range(sub):
            if integ == 0:
                if i_sub == 0 and q[0] == m0 and q[1] == m1:  # the terms at the reading
                    tr[0], tr[1], tr[2], tr[3] = c1, s1, c2, s2
                else:
                    tr[0], tr[1] = math.cos(q[0]), math.sin(q[0])
                    tr[2], tr[3] = math.cos(q[1]), math.sin(q[1])
                _rk4(PP, q, v, tau, h, tr)
            else:
                _euler(PP, q, v, tau, h)
        code = _check_state(q, v, st, bound, info)
        if code != OK:
            stop_k = k + 1
            break
    _finish(info, code, stop_k, q, v, tau)
    return j


# ----------------------------------------------------------------------------------------------
# the loop for URDF robots (kinematic trees, robotfb.robots.tree)


@njit(cache=True, error_model="numpy")
def _task_x_e(TG, TK, Re, pe, xd, x, e, R1, R2, r3):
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
        tree.log3(R1, r3)
        x[3], x[4], x[5] = r3[0], r3[1], r3[2]
        tree.exp3(xd[3:6], R1)
        for r in range(3):  # R2 = R0 exp3(xd_rot)
            for c in range(3):
                R2[r, c] = (
                    TG[15 + 3 * r] * R1[0, c]
                    + TG[16 + 3 * r] * R1[1, c]
                    + (TG[17 + 3 * r] * R1[2, c])
                )
        for r in range(3):  # R1 = Rd Re^T
            for c in range(3):
                R1[r, c] = R2[r, 0] * Re[c, 0] + R2[r, 1] * Re[c, 1] + R2[r, 2] * Re[c, 2]
        tree.log3(R1, r3)
        e[3], e[4], e[5] = r3[0], r3[1], r3[2]
    else:
        for r in range(mt):
            x[r] = pe[TK[4 + r]]
            e[r] = xd[r] - x[r]


@njit(cache=True, error_model="numpy")
def _task_solve(TG, TK, J, b, out, A, y):
    """``J^{-1} b``, or ``J^T (J J^T + lambda^2 I)^{-1} b`` for a redundant robot (the
    reference path's task_solve); False when the matrix is exactly singular."""
    mt, n = J.shape
    if TK[3] == 0:
        for r in range(mt):
            y[r] = b[r]
            for c in range(n):
                A[r, c] = J[r, c]
        return tree.lu_solve(A, y, out)
    for r in range(mt):
        y[r] = b[r]
        for c in range(mt):
            s = 0.0
            for i in range(n):
                s += J[r, i] * J[c, i]
            A[r, c] = s
        A[r, r] += TG[24]
    ok = tree.lu_solve(A, y, b)  # b <- (J J^T + lambda^2 I)^{-1} b
    for i in range(n):
        s = 0.0
        for r in range(mt):
            s += J[r, i] * b[r]
        out[i] = s
    return ok


@njit(cache=True, error_model="numpy")
def _near_singular(J, max_cond, A, L2, info):
    """The stop rule ``sigma_min <= sigma_max / max_cond`` on J.

    The singular values are those of LAPACK's SVD, as in the reference loop, but the SVD runs
    only when the cheap bound ``cond(J)^2 <= ||J J^T||_F ||(J J^T)^{-1}||_F`` (Cholesky) does
    not already show the condition number below ``max_cond``.
    """
    mt, n = J.shape
    fro = 0.0
    for r in range(mt):
        for c in range(mt):
            s = 0.0
            for i in range(n):
                s += J[r, i] * J[c, i]
            A[r, c] = s
            fro += s * s
    fro = math.sqrt(fro)
    ok = tree.cholesky(A, mt)  # J J^T = L L^T
    if ok:
        # L^-1 (lower triangle) into L2
        for c in range(mt):
            for r in range(c, mt):
                s = 1.0 if r == c else 0.0
                for k in range(c, r):
                    s -= A[r, k] * L2[k, c]
                L2[r, c] = s / A[r, r]
        inv = 0.0  # ||(J J^T)^-1||_F^2 = ||L^-T L^-1||_F^2
        for r in range(mt):
            for c in range(mt):
                s = 0.0
                for k in range(max(r, c), mt):
                    s += L2[k, r] * L2[k, c]
                inv += s * s
        if fro * math.sqrt(inv) < max_cond * max_cond * (1.0 - 1e-9):
            return False
    sv = np.linalg.svd(J)[1]
    big, small = sv[0], sv[-1]
    if small <= big / max_cond:
        info[0] = big / small if small > 0 else np.inf
        info[1] = small
        return True
    return False


@njit(cache=True, nogil=True, error_model="numpy")
def _loop_tree(
    n_steps, dt, sub, integ, every,
    PT, MT, XD, XD1, XD2, alpha, Kc,
    kind, OP, st,
    noise, use_noise, delta, delay, tlim, use_lim,
    bound, max_cond, q0, dq0,
    T, Q, DQ, QH, DQH, X, XDR, E, TAU, info,
):  # fmt: skip
    """The loop of :func:`_loop` for URDF robots: plant ``PT`` and model ``MT`` are
    ``(TI, TF, TG, TK)`` arrays of :func:`robotfb.robots.tree.tree_of`."""
    PTI, PTF, PTG, PTK = PT
    MTI, MTF, MTG, MTK = MT
    n = q0.size
    mt = MTK[2]
    q, v, tau, qh, qhd, w, line, qm, work, acc = _loop_state(q0, dq0, delay)
    # kinematics/dynamics scratch (shared by model and plant: each use recomputes them)
    R = np.zeros((n + 1, 3, 3))
    for r in range(3):
        R[0, r, r] = 1.0
    p = np.zeros((n + 1, 3))
    S = np.zeros((n + 1, 6))
    IC = np.zeros((n + 1, 10))
    CC = np.zeros((n + 1, 10))
    V = np.zeros((n + 1, 6))
    W = np.zeros((n + 1, 6))
    A = np.zeros((n + 1, 6))
    F = np.zeros((n + 1, 6))
    M = np.zeros((n, n))
    b = np.zeros(n)
    Re = np.zeros((3, 3))
    R1 = np.zeros((3, 3))
    R2 = np.zeros((3, 3))
    r3 = np.zeros(3)
    pe = np.zeros(3)
    J6 = np.zeros((6, n))
    J = np.zeros((mt, n))
    x = np.zeros(mt)
    e = np.zeros(mt)
    xt = np.zeros(mt)
    et = np.zeros(mt)
    rhs = np.zeros(mt)
    Am = np.zeros((mt, max(mt, n)))
    ym = np.zeros(mt)
    L2 = np.zeros((mt, mt))
    jd = np.zeros(6)
    a = np.zeros(n)
    cw = np.zeros(n)
    # RK4 stages
    qs = np.zeros(n)
    k1 = np.zeros(n)
    k2 = np.zeros(n)
    k3 = np.zeros(n)
    k4 = np.zeros(n)
    v2 = np.zeros(n)
    v3 = np.zeros(n)
    v4 = np.zeros(n)
    fd_work = (R, p, S, IC, CC, V, W, A, F, M, b)  # the plant's forward dynamics' scratch
    h = dt / sub
    j = 0
    code = OK
    stop_k = -1
    for k in range(n_steps + 1):
        t = k * dt
        _sense(k, q, noise, use_noise, delta, delay, line, qm)
        # task context: the model's kinematics at the reading
        tree.fk(MTI, MTF, qm, R, p, S)
        tree.frame_pose(MTG, MTK, R, p, Re, pe)
        tree.frame_jacobian(MTI, MTK, S, pe, J6)
        for r in range(mt):
            for c in range(n):
                J[r, c] = J6[MTK[4 + r], c]
        if _near_singular(J, max_cond, Am, L2, info):
            code = SINGULAR
            stop_k = k
            break
        _task_x_e(MTG, MTK, Re, pe, XD[k], x, e, R1, R2, r3)
        for r in range(mt):
            rhs[r] = XD1[k, r] + alpha * e[r]
        _task_solve(MTG, MTK, J, rhs, w, Am, ym)  # (28)
        tree.inertias(MTF, R, p, IC)  # the model's link and composite inertias at the reading
        tree.composite(MTI, IC, CC)
        if kind == HIGH_GAIN and OP[3] > 0:
            tree.forward_dynamics_at(MTI, MTF, MTG, st[n : 2 * n], tau, acc, S, IC, CC, V, W, A,
                                     F, M, b)  # fmt: skip
        _observer(kind, OP, st, qm, w, v, acc, qh, qhd, work)
        # controller (37) with Omega1 (32):
        #   M J^{-1}(xd'' + alpha xd' - Jdot(q, qh') w) - alpha M qh' + Vm(q, qh') w + Fd qh' + G
        tree.bilinear_rnea(MTI, MTG, S, IC, qhd, w, True, cw, V, W, A, F)  # Vm(q, qh') w + G
        tree.jdot_times(MTI, MTK, S, V, pe, w, jd)  # V: the body velocities at qh'
        for r in range(mt):
            rhs[r] = XD2[k, r] + alpha * XD1[k, r] - jd[MTK[4 + r]]
        _task_solve(MTG, MTK, J, rhs, a, Am, ym)
        tree.crba(MTI, MTF, S, CC, M)
        for i in range(n):
            u = 0.0
            for c in range(n):
                u += M[i, c] * (a[c] - alpha * qhd[c])
            jte = 0.0
            for r in range(mt):
                jte += J[r, i] * e[r]
            om = u + cw[i] + MTF[i + 1, 29] * qhd[i]
            tau[i] = om + Kc[i] * (w[i] - qhd[i] + alpha * (qm[i] - qh[i])) + jte
        if use_lim:
            for i in range(n):
                tau[i] = min(max(tau[i], -tlim[i]), tlim[i])
        if k % every == 0:
            T[j] = t
            if use_noise or delta > 0 or delay > 0:
                tree.fk(PTI, PTF, q, R, p, S)
                tree.frame_pose(PTG, PTK, R, p, Re, pe)
                _task_x_e(PTG, PTK, Re, pe, XD[k], xt, et, R1, R2, r3)
                _task_x_e(MTG, MTK, Re, pe, XD[k], x, e, R1, R2, r3)  # error: the model's R0
                for r in range(mt):
                    x[r] = xt[r]
            for i in range(n):
                Q[j, i], DQ[j, i], QH[j, i] = q[i], v[i], qh[i]
                DQH[j, i], TAU[j, i] = qhd[i], tau[i]
            for r in range(mt):
                X[j, r], XDR[j, r], E[j, r] = x[r], XD[k, r], e[r]
            j += 1
        fin = True
        for i in range(n):
            fin = fin and math.isfinite(tau[i])
        if not fin:
            code = NONFINITE_TAU
            stop_k = k
            break
        if k == n_steps:
            break
        for _ in range(sub):
            if integ == 0:
                tree.forward_dynamics(PTI, PTF, PTG, q, v, tau, k1, *fd_work)
                for i in range(n):
                    v2[i] = v[i] + 0.5 * h * k1[i]
                    qs[i] = q[i] + 0.5 * h * v[i]
                tree.forward_dynamics(PTI, PTF, PTG, qs, v2, tau, k2, *fd_work)
                for i in range(n):
                    v3[i] = v[i] + 0.5 * h * k2[i]
                    qs[i] = q[i] + 0.5 * h * v2[i]
                tree.forward_dynamics(PTI, PTF, PTG, qs, v3, tau, k3, *fd_work)
                for i in range(n):
                    v4[i] = v[i] + h * k3[i]
                    qs[i] = q[i] + h * v3[i]
                tree.forward_dynamics(PTI, PTF, PTG, qs, v4, tau, k4, *fd_work)
                for i in range(n):
                    q[i] = q[i] + (h / 6.0) * (v[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i])
                    v[i] = v[i] + (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            else:
                tree.forward_dynamics(PTI, PTF, PTG, q, v, tau, k1, *fd_work)
                for i in range(n):
                    v[i] = v[i] + h * k1[i]
                    q[i] = q[i] + h * v[i]
        code = _check_state(q, v, st, bound, info)
        if code != OK:
            stop_k = k + 1
            break
    _finish(info, code, stop_k, q, v, tau)
    return j


# ----------------------------------------------------------------------------------------------
# Python side


def _planar2_params(robot: Any) -> Array:
    o = robot.options
    return np.array([o.l1, o.l2, o.p1, o.p2, o.p3, o.p4, o.p5, o.p6, o.p7], dtype=float)


def _engine(setup: Setup) -> tuple[str | None, str | None]:
    """The compiled loop for a setup (``"planar2"`` or ``"tree"``) and None, or None and why
    none covers it."""
    from robotfb.robots.planar2 import Planar2

    if type(setup.observer).__module__.split(".")[:2] != ["robotfb", "observers"]:
        return None, f"observer {setup.observer.name!r} is a plugin (no compiled kernel)"
    if type(setup.plant) is Planar2 and type(setup.model) is Planar2:
        if setup.trajectory.n != 2:
            return None, "the trajectory is not planar"
        return "planar2", None
    for role, robot in (("robot", setup.plant), ("model", setup.model)):
        why = tree.unsupported_model(robot)
        if why is not None:
            return None, f"the fast path covers planar2 and URDF robots ({role}: {why})"
    if setup.plant.n != setup.model.n or setup.plant.m != setup.model.m:
        return None, "robot and model differ in joints or task coordinates"
    if setup.plant.task != setup.model.task:
        return None, "robot and model have different task modes"
    return "tree", None


def unsupported(setup: Setup) -> str | None:
    """Why the fast path cannot run this setup, or None when it can."""
    return _engine(setup)[1]


def _observer_params(setup: Setup) -> tuple[int, Array]:
    from robotfb.observers.dirty_derivative import DirtyDerivativeObserver
    from robotfb.observers.exact import ExactObserver
    from robotfb.observers.high_gain import HighGainObserver
    from robotfb.observers.kalman import KalmanObserver
    from robotfb.observers.levant import LevantObserver
    from robotfb.observers.model_free import ModelFreeObserver

    obs = setup.observer
    dt = obs.dt
    if isinstance(obs, ModelFreeObserver):
        kind = _MF_MODES[obs.options.discretization]
        parts = [
            [dt],
            obs._Ko1,
            obs._Ko2p1,
            obs._Ko3,
            obs._Kc,
            obs._pred,
            obs._Ad.ravel(),
            obs._Bd.ravel(),
        ]
        return kind, np.concatenate([np.asarray(p, float).ravel() for p in parts])
    if isinstance(obs, HighGainObserver):
        return HIGH_GAIN, np.array([dt, obs._k1, obs._k2, 1.0 if obs._model is not None else 0.0])
    if isinstance(obs, DirtyDerivativeObserver):
        return DIRTY, np.array([dt, obs._a])
    if isinstance(obs, LevantObserver):
        return LEVANT, np.array([dt, obs._k1, obs._k2])
    if isinstance(obs, KalmanObserver):
        return KALMAN, np.concatenate([[dt, float(obs.m)], obs.F.ravel(), obs.K])
    if isinstance(obs, ExactObserver):
        return EXACT, np.array([dt])
    raise TypeError(f"no compiled kernel for observer {obs.name!r}")


def noise_draws(setup: Setup, n_samples: int) -> Array:
    """The sensor noise of every sample, drawn as :class:`~robotfb.sim.sensing.Sensor` does."""
    s = setup.sensor
    if not s.noise_std:
        return np.zeros((1, setup.n))
    rng = np.random.default_rng(s.seed)
    return np.ascontiguousarray(rng.normal(0.0, s.noise_std, (n_samples, setup.n)))


_WARM: set[str] = set()


def _warm(loop: Any, dt: float, args: tuple, rec: list, info: Array) -> float | None:
    """Compile (or load from numba's cache) a loop before timing it: a zero-step call.

    Returns the seconds it took the first time in a process, None afterwards.
    """
    name = loop.__name__
    if name in _WARM:
        return None
    t0 = time.perf_counter()
    copies = tuple(x.copy() if isinstance(x, np.ndarray) else x for x in args)
    loop(0, dt, *copies, *(r.copy() for r in rec), info.copy())
    _WARM.add(name)
    return time.perf_counter() - t0


def run_fast(setup: Setup, grid: tuple[Array, Array, Array] | None = None) -> SimResult:
    """Run a setup on the compiled loop (call :func:`unsupported` first).

    ``grid`` is the trajectory on the sample grid when already computed (batches share it).
    """
    from robotfb.sim.simulate import reference_grid, settings_of, stop_cause

    cfg = setup.config
    sim, stop = cfg.simulation, cfg.stop
    n, dt = setup.n, sim.dt
    n_steps = sim.n_steps
    every = sim.record_every
    m = n_steps // every + 1
    XD, XD1, XD2 = reference_grid(setup, n_steps) if grid is None else grid
    kind, OP = _observer_params(setup)
    sens = setup.sensor
    noise = noise_draws(setup, n_steps + 1)
    # initial state from the first reading, as the reference loop makes it
    q_first = sens.fresh().read(setup.q0)
    st = np.ascontiguousarray(setup.observer.init(q_first, setup.qh0, setup.y0), dtype=float)
    lim = setup.torque_limit
    engine, _ = _engine(setup)
    mt = XD.shape[1]
    rec = [np.empty(m)] + [np.empty((m, n)) for _ in range(4)]
    rec += [np.empty((m, mt)) for _ in range(3)] + [np.empty((m, n))]
    info = np.zeros(4 + 3 * n)
    if engine == "planar2":
        loop = _loop
        robots: tuple = (_planar2_params(setup.plant), _planar2_params(setup.model))
    else:
        loop = _loop_tree
        pt, mdl = tree.tree_of(setup.plant), tree.tree_of(setup.model)
        robots = ((pt.TI, pt.TF, pt.TG, pt.TK), (mdl.TI, mdl.TF, mdl.TG, mdl.TK))
    args = (
        sim.substeps, 0 if sim.integrator == "rk4" else 1, every,
        *robots, XD, XD1, XD2,
        float(setup.gains.alpha), np.ascontiguousarray(setup.gains.Kc, dtype=float),
        kind, OP, st,
        noise, bool(sens.noise_std), float(sens.delta), int(sens.delay),
        np.full(n, np.inf) if lim is None else np.asarray(lim, float), lim is not None,
        float(stop.state_bound), float(stop.max_condition),
        setup.q0.astype(float), setup.dq0.astype(float),
    )  # fmt: skip
    load = _warm(loop, dt, args, rec, info)
    wall0 = time.perf_counter()
    j = loop(n_steps, dt, *args, *rec, info)
    wall = time.perf_counter() - wall0
    code, stop_k = int(info[2]), int(info[3])
    q, v, tau = info[4 : 4 + n], info[4 + n : 4 + 2 * n], info[4 + 2 * n : 4 + 3 * n]
    cause = None
    if code != OK:
        cause = stop_cause(_RULES[code], setup, q=q, v=v, tau=tau, value=info[0], sigma_min=info[1])
    t, Q, DQ, QH, DQH, X, XDR, E, TAU = (a if j == a.shape[0] else a[:j].copy() for a in rec)
    settings = settings_of(setup)
    settings["engine"] = "fast (compiled)"
    if load is not None:
        settings["fast path compile/load in this process [s]"] = round(load, 3)
    return SimResult(
        t=t,
        q=Q,
        dq=DQ,
        qh=QH,
        dqh=DQH,
        x=X,
        xd=XDR,
        e=E,
        tau=TAU,
        settings=settings,
        completed=code == OK,
        stop_time=None if code == OK else stop_k * dt,
        stop_cause=cause,
        wall_time=wall,
    )
