"""Task-space Slotine-Li (passivity-based) tracking controller with the observer's estimate::

    qr'  = J^+(q) (xd' + lambda e)
    qr'' = J^+(q) (xd'' + lambda (xd' - J qh') - Jdot(q, qh') qr')
    s    = qr' - qh'
    tau  = M(q) qr'' + Vm(q, qh') qr' + Fd qr' + G(q) + Kd s + tau_ns

The known-parameter form of Slotine and Li, "On the adaptive control of robot manipulators",
IJRR 6(3), 1987, eq. (8) with the task-space reference velocity of Slotine and Li, *Applied
Nonlinear Control*, Prentice Hall 1991, Sec. 9.3; with an observer's estimate in place of q'
as in Berghuis and Nijmeijer, "A passivity approach to controller-observer design for robots",
IEEE Trans. Robot. Autom. 9(6), 1993. Null space (a redundant arm): the law damps self-motion
itself (Kd s), so, as for the paper's (37), the posture enters as a self-motion velocity ``nu =
N kv (q_c - q)``, ``kv = kp / kd``, ``N = I - J^T (J J^T)^{-1} J``, added to qr' (and to the
observer's w: :func:`robotfb.control.base.velocity_context`), with the null-space part of
qr'' fed forward, ``M N qr''`` (:func:`robotfb.control.base.null_feedforward`); default kp = 4
1/s^2: kv = 0.4 1/s.

Default gains (not in any paper; shown in the settings): ``lambda = 5`` 1/s on every task
coordinate, ``Kd = 10 diag M(q0)`` N m s/rad (the rule of the default Kc).
"""

from __future__ import annotations

from collections import namedtuple
from typing import Any

import numpy as np
from pydantic import Field

from robotfb.control.base import (
    ControllerBase,
    ControllerKernels,
    ControllerOptions,
    desired_ahead,
    null_feedforward,
    per_row,
    rounded,
    velocity_context,
)
from robotfb.kernels import kernel
from robotfb.validators import NonNegativeGains, PositiveGains

#: ``alpha`` (1/s, for the observer's w), ``lam`` (m, 1/s), ``Kd`` (n, N m s/rad), ``ns``.
SLParams = namedtuple("SLParams", "alpha lam Kd ns")


class SlotineLiOptions(ControllerOptions):
    """Options of the task-space Slotine-Li controller."""

    ns_kp: float = Field(4.0, ge=0, description="null-space posture rate kp, 1/s^2 (kv = kp/kd)")
    lam: PositiveGains = Field(
        5.0, description="sliding-surface rate lambda per task coordinate, 1/s"
    )
    kd_rate: float = Field(10.0, gt=0, description="default Kd = kd_rate diag M(q0), 1/s")
    Kd: NonNegativeGains | None = Field(
        None, description="joint damping per joint, N m s/rad (default kd_rate diag M(q0))"
    )


@kernel(inline="always")
def sl_torque(fam, P, W, CP, xd1, xd2, q, qh, qhd, C, tau):
    """``M qr'' + Vm(q, qh') qr' + Fd qr' + G + Kd (qr' - qh') + tau_ns`` into ``tau``."""
    n = q.size
    m = C.e.size
    for r in range(m):
        C.b[r] = xd1[r] + CP.lam[r] * C.e[r]
    ok = fam.solve(P, W, C.J, C.b, C.v)  # qr'
    if CP.ns.on and n > m:  # the self-motion velocity nu of the context
        for i in range(n):
            C.v[i] += C.nu[i]
    fam.jdot_w(P, W, qhd, C.v, C.jd)  # Jdot(q, qh') qr'
    for r in range(m):
        jv = 0.0
        for c in range(n):
            jv += C.J[r, c] * qhd[c]
        C.rhs[r] = xd2[r] + CP.lam[r] * (xd1[r] - jv) - C.jd[r]
    if not fam.solve(P, W, C.J, C.rhs, C.a):  # qr''
        ok = False
    fam.mass(P, W, C.M)
    fam.bias(P, W, qhd, C.v, C.cw)  # Vm(q, qh') qr' + G
    fam.friction(P, C.v, C.fq)  # Fd qr'
    for i in range(n):
        u = 0.0
        for c in range(n):
            u += C.M[i, c] * C.a[c]
        tau[i] = u + C.cw[i] + C.fq[i] + CP.Kd[i] * (C.v[i] - qhd[i])
    if CP.ns.on and n > m:  # qr' at t + h: xd' + lambda e to first order in h
        for r in range(m):
            C.rhs[r] = desired_ahead(r, C.J, qhd, xd1, xd2, C.e, CP.lam[r])
        if not null_feedforward(fam, P, W, CP.ns, q, qhd, C, C.v, tau):
            ok = False
    return ok


class SlotineLiController(ControllerBase):
    """Task-space Slotine-Li: M qr'' + Vm(q, qh') qr' + Fd qr' + G + Kd (qr' - qh')."""

    name = "slotine-li"
    description = "task-space Slotine-Li passivity-based tracking with qh' (Slotine & Li 1987)"
    Options = SlotineLiOptions
    kernels = ControllerKernels(velocity_context, sl_torque)
    null_law = "qr' + N kv (q_c - q), N = I - J^T (J J^T)^{-1} J, kv = kp / kd; + M N qr''"

    def __init__(self, options: SlotineLiOptions | None = None, context: Any = None) -> None:
        o = self._setup(options, context)
        self.lam = per_row(o.lam, self.m, "lam")
        if np.any(self.lam <= 0):
            raise ValueError("lam must be > 0")
        kd = o.kd_rate * np.diag(self.M0)
        self.Kd = kd.copy() if o.Kd is None else per_row(o.Kd, self.n, "Kd")
        if np.any(self.Kd <= 0):
            raise ValueError("Kd must be > 0")
        self.params = SLParams(float(self.gains.alpha), self.lam, self.Kd, self._null())

    def describe(self) -> dict[str, Any]:
        """Settings: the gains and how they were set."""
        o = self.options
        return {
            "law": "M qr'' + Vm(q, qh') qr' + Fd qr' + G + Kd (qr' - qh'), qr' = J^+(xd' + lam e)",
            "lambda [1/s]": rounded(self.lam),
            "Kd [N m s/rad]": rounded(self.Kd),
            "Kd source": "given" if o.Kd is not None else f"{o.kd_rate:g} 1/s x diag M(q0)",
            **super().describe(),
        }
