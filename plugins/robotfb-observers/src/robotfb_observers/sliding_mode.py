"""A task-space sliding-mode tracking controller with a boundary layer, as a robotfb
controller plugin on the compiled driver (its kernels written with ``robotfb.kernels.kernel``).

With the observer's estimate qh' in place of q' (e' = xd' - J qh')::

    s   = e' + lambda e                                   (sliding variable, task space)
    a   = J^+ (xd'' + lambda e' - Jdot(q, qh') qh')
    tau = M a + Vm(q, qh') qh' + Fd qh' + G + J^T K sat(s / phi) + tau_ns

``sat`` the unit saturation per coordinate (the boundary layer of width phi that removes the
chattering of sgn). Slotine and Li, *Applied Nonlinear Control*, Prentice Hall 1991, Sec. 7.2
(sliding surface) and 7.3 (boundary layer); task-space form Sec. 9.1. tau_ns: robotfb's
null-space term (:mod:`robotfb.control.base`).

Default gains (not in the book; shown in the settings): lambda = 10 1/s, phi = 0.05 m/s, ``K =
k_rate * phi * lambda * diag Lambda(q0)`` with k_rate = 10 1/s (inside the boundary layer the
law is a task PD with the rate of the built-in defaults).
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
    null_space,
    per_row,
    rounded,
    shared_context,
    task_inertia,
)
from robotfb.kernels import kernel

#: ``alpha`` (the observer's w), ``lam`` (1/s), ``K`` (m, N), ``phi`` (m/s), ``ns``.
SMParams = namedtuple("SMParams", "alpha lam K phi ns")


class SlidingModeOptions(ControllerOptions):
    """Options of the sliding-mode controller."""

    lam: float = Field(10.0, gt=0, description="sliding-surface rate lambda, 1/s")
    phi: float = Field(0.05, gt=0, description="boundary-layer width phi, m/s")
    k_rate: float = Field(10.0, gt=0, description="default K = k_rate phi lambda Lambda(q0)")
    K: float | tuple[float, ...] | None = Field(None, description="switching gain per row, N")


@kernel(inline="always")
def sm_torque(fam, P, W, CP, xd1, xd2, q, qh, qhd, C, tau):
    """The sliding-mode torque into ``tau``; False when J is exactly singular."""
    n = q.size
    m = C.e.size
    fam.jdot_w(P, W, qhd, qhd, C.jd)
    for r in range(m):
        jv = 0.0
        for c in range(n):
            jv += C.J[r, c] * qhd[c]
        de = xd1[r] - jv
        C.rhs[r] = xd2[r] + CP.lam * de - C.jd[r]
        s = (de + CP.lam * C.e[r]) / CP.phi
        C.b[r] = CP.K[r] * min(1.0, max(-1.0, s))  # K sat(s / phi)
    ok = fam.solve(P, W, C.J, C.rhs, C.a)
    fam.mass(P, W, C.M)
    fam.bias(P, W, qhd, qhd, C.cw)
    fam.friction(P, qhd, C.fq)
    for i in range(n):
        u = 0.0
        for c in range(n):
            u += C.M[i, c] * C.a[c]
        jt = 0.0
        for r in range(m):
            jt += C.J[r, i] * C.b[r]
        tau[i] = u + C.cw[i] + C.fq[i] + jt
    if not null_space(fam, P, W, CP.ns, q, qhd, C, tau):
        ok = False
    return ok


class SlidingModeController(ControllerBase):
    """Task-space sliding mode with a boundary layer (Slotine & Li 1991), a plugin controller."""

    name = "sliding-mode"
    description = "task-space sliding mode with boundary layer (Slotine & Li 1991), plugin"
    Options = SlidingModeOptions
    kernels = ControllerKernels(shared_context, sm_torque)

    def __init__(self, options: SlidingModeOptions | None = None, context: Any = None) -> None:
        o = self._setup(options, context)
        lam_x = np.diag(task_inertia(self.model, self.q0))
        k = o.k_rate * o.phi * o.lam * lam_x if o.K is None else per_row(o.K, self.m, "K")
        self.K = np.ascontiguousarray(k, dtype=float)
        self.params = SMParams(float(self.gains.alpha), float(o.lam), self.K, float(o.phi),
                               self._null())  # fmt: skip

    def describe(self) -> dict[str, Any]:
        """Settings: the law and its gains."""
        o = self.options
        return {
            "law": "M J^+ (xd'' + lam e' - Jdot qh') + Vm qh' + Fd qh' + G + J^T K sat(s/phi)",
            "lambda [1/s]": o.lam,
            "phi [m/s]": o.phi,
            "K [N]": rounded(self.K),
            "K source": "given" if o.K is not None else f"{o.k_rate:g} phi lambda Lambda(q0)",
            **super().describe(),
        }


def reference(ctrl: Any, q: Any, qh: Any, qhd: Any, xd: Any, xd1: Any, xd2: Any) -> Any:
    """The torque in numpy from the model's Python methods (independent of the kernels)."""
    from robotfb.control.reference import null_space_torque

    model = ctrl.model
    x, J = model.kinematics(q)
    e = model.task_error(xd, x)
    de = xd1 - J @ qhd
    s = np.clip((de + ctrl.params.lam * e) / ctrl.params.phi, -1.0, 1.0)
    a = model.task_solve(J, xd2 + ctrl.params.lam * de - model.jacobian_dot(q, qhd) @ qhd)
    tau = (model.mass(q) @ a + model.coriolis(q, qhd) @ qhd + model.Fd @ qhd + model.gravity(q)
           + J.T @ (ctrl.K * s))  # fmt: skip
    return tau + null_space_torque(ctrl, q, qhd)
