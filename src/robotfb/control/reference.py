"""Each built-in controller's torque evaluated independently of its kernels: plain numpy over
the model's Python methods (``kinematics``, ``jacobian_dot``, ``mass``, ``coriolis``,
``gravity``, ``Fd``, ``task_error``, ``task_solve``), written from the equations in the
controllers' modules. :func:`robotfb.control.conformance.check_controller` compares a
controller's compiled step with it at fixed states.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

Array = np.ndarray


def _common(ctrl: Any, q: Array, xd: Array) -> tuple[Any, Array, Array, Callable[..., Array]]:
    model = ctrl.model
    x, J = model.kinematics(q)
    e = model.task_error(xd, x)  # (23)
    return model, J, e, lambda b: model.task_solve(J, b)


def _projector(ctrl: Any, q: Array) -> Array | None:
    """The dynamically consistent null-space projector ``N^T = I - J^T Lambda J M^{-1}``,
    ``Lambda = (J M^{-1} J^T)^{-1}`` (Khatib 1987), at q for a redundant arm with the term on,
    else None (dense inverses, independent of the kernels' Cholesky factorisations)."""
    n = q.size
    model = ctrl.model
    _, J = model.kinematics(q)
    if not ctrl.params.ns.on or n <= J.shape[0]:
        return None
    Minv = np.linalg.inv(model.mass(q))
    Lam = np.linalg.inv(J @ Minv @ J.T)
    return np.eye(n) - J.T @ Lam @ J @ Minv


def null_space_torque(ctrl: Any, q: Array, qhd: Array) -> Array:
    """``N^T M (kp (q_c - q) - kd qh')`` for a redundant arm with the term on, else 0."""
    ns = ctrl.params.ns
    N = _projector(ctrl, q)
    if N is None:
        return np.zeros(q.size)
    z = ns.kp * (ns.qc - q) - ns.kd * qhd
    return N @ (ctrl.model.mass(q) @ z)


def null_velocity(ctrl: Any, q: Array) -> Array:
    """``nu = N (kp / kd) (q_c - q)``, ``N = I - J^+ J`` with numpy's exact pseudo-inverse
    (SVD), for a redundant arm with the term on, else 0: the self-motion velocity the laws with
    joint damping add to their desired joint velocity."""
    ns = ctrl.params.ns
    _, J = ctrl.model.kinematics(q)
    if not ns.on or q.size <= J.shape[0]:
        return np.zeros(q.size)
    return (np.eye(q.size) - np.linalg.pinv(J) @ J) @ (ns.kp / ns.kd * (ns.qc - q))


def null_feedforward(
    ctrl: Any, q: Array, qhd: Array, e: Array, xd1: Array, xd2: Array, rate: Any, w: Array
) -> Array:
    """``M N w'``, ``N = I - J^+ J`` (numpy's pseudo-inverse), ``w' = (w(t + h, q + h qh') -
    w) / h`` with ``w(t + h, p) = J(p)^+ (xd' + h xd'' + rate (e + h (xd' - J qh'))) + nu(p)``
    (the model's ``task_solve``), h = FF_H, for a redundant arm with the term on, else 0."""
    from robotfb.control.base import FF_H

    if not null_velocity(ctrl, q).any():
        return np.zeros(q.size)
    model = ctrl.model
    J = model.kinematics(q)[1]
    h = FF_H
    b = xd1 + h * xd2 + rate * (e + h * (xd1 - J @ qhd))
    p = q + h * qhd
    wp = model.task_solve(model.kinematics(p)[1], b) + null_velocity(ctrl, p)
    N = np.eye(q.size) - np.linalg.pinv(J) @ J
    return model.mass(q) @ (N @ ((wp - w) / h))


def paper(ctrl: Any, q: Array, qh: Array, qhd: Array, xd: Array, xd1: Array, xd2: Array) -> Array:
    """(37) with Omega1 of (32), ``W_J a = -J^{-1} Jdot J^{-1} a``; the term ``M J^{-1} alpha J
    qh'`` of (32) as ``alpha M qh'`` (the same for square J; for a redundant arm the form
    :mod:`robotfb.control.task_space` documents)."""
    model, J, e, inv = _common(ctrl, q, xd)
    a, Kc = ctrl.params.alpha, ctrl.params.Kc
    w = inv(xd1 + a * e) + null_velocity(ctrl, q)  # (28), plus the null-space term's nu
    M = model.mass(q)
    Jd = model.jacobian_dot(q, qhd)
    WJ = -inv(Jd @ w)  # W_J(q, qh') (xd' + alpha e)
    om = (M @ WJ + M @ inv(xd2 + a * xd1) - a * M @ qhd + model.coriolis(q, qhd) @ w
          + model.Fd @ qhd + model.gravity(q))  # (32)  # fmt: skip
    tau = om + Kc * (w - qhd + a * (q - qh)) + J.T @ e  # (37)
    if null_velocity(ctrl, q).any():  # the term on: -alpha M J^+ J qh' in place of -alpha M qh'
        tau = tau + a * M @ ((np.eye(q.size) - np.linalg.pinv(J) @ J) @ qhd)
    return tau + null_feedforward(ctrl, q, qhd, e, xd1, xd2, a, w)


def pd_gravity(
    ctrl: Any, q: Array, qh: Array, qhd: Array, xd: Array, xd1: Array, xd2: Array
) -> Array:
    """``J^T (Kp e + Kd (xd' - J qh')) + G``."""
    model, J, e, _ = _common(ctrl, q, xd)
    f = ctrl.Kp * e + ctrl.Kd * (xd1 - J @ qhd)
    return J.T @ f + model.gravity(q) + null_space_torque(ctrl, q, qhd)


def computed_torque(
    ctrl: Any, q: Array, qh: Array, qhd: Array, xd: Array, xd1: Array, xd2: Array
) -> Array:
    """``M J^+ (xd'' + Kd (xd' - J qh') + Kp e - Jdot qh') + Vm qh' + Fd qh' + G``."""
    model, J, e, inv = _common(ctrl, q, xd)
    acc = inv(xd2 + ctrl.Kd * (xd1 - J @ qhd) + ctrl.Kp * e - model.jacobian_dot(q, qhd) @ qhd)
    tau = (model.mass(q) @ acc + model.coriolis(q, qhd) @ qhd + model.Fd @ qhd
           + model.gravity(q))  # fmt: skip
    return tau + null_space_torque(ctrl, q, qhd)


def slotine_li(
    ctrl: Any, q: Array, qh: Array, qhd: Array, xd: Array, xd1: Array, xd2: Array
) -> Array:
    """``M qr'' + Vm(q, qh') qr' + Fd qr' + G + Kd (qr' - qh')``."""
    model, J, e, inv = _common(ctrl, q, xd)
    lam = ctrl.lam
    qr1 = inv(xd1 + lam * e) + null_velocity(ctrl, q)
    qr2 = inv(xd2 + lam * (xd1 - J @ qhd) - model.jacobian_dot(q, qhd) @ qr1)
    tau = (model.mass(q) @ qr2 + model.coriolis(q, qhd) @ qr1 + model.Fd @ qr1
           + model.gravity(q) + ctrl.Kd * (qr1 - qhd))  # fmt: skip
    return tau + null_feedforward(ctrl, q, qhd, e, xd1, xd2, lam, qr1)


#: the independent torque of each built-in controller, by name
REFERENCES: dict[str, Callable[..., Array]] = {
    "paper": paper,
    "pd-gravity": pd_gravity,
    "computed-torque": computed_torque,
    "slotine-li": slotine_li,
}
