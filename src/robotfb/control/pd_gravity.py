"""Task-space PD plus gravity compensation (transpose Jacobian), with the observer's estimate::

    tau = J^T(q) (Kp e + Kd (xd' - J(q) qh')) + G(q) + tau_ns

e = xd - x (23) at the reading q, qh' the observer's velocity estimate, tau_ns the null-space
term of :mod:`robotfb.control.base`. Takegaki and Arimoto, "A new feedback method for dynamic
control of manipulators", J. Dyn. Syst. Meas. Control 103(2), 1981 (regulation); Siciliano et
al., *Robotics*, Springer 2009, Sec. 8.6.1, eq. (8.110) (with the desired velocity in the
damping term, as for tracking). Model-based only through G.

Default gains (not in any paper; shown in the settings): per task coordinate, ``Kp = omega^2
Lambda_rr(q0)``, ``Kd = 2 zeta omega Lambda_rr(q0)`` with the task-space inertia ``Lambda =
(J M^{-1} J^T)^{-1}`` of the model at q0, omega = 5 rad/s and zeta = 1: about the same
closed-loop rate on every robot, the rule of the default ``Kc = 10 diag M(q0)`` (omega = 10
made the Kalman observer diverge on planar2 with a 12-bit encoder and noise 1e-4 rad:
benchmarks/controllers_table.py).
"""

from __future__ import annotations

from collections import namedtuple
from typing import Any

import numpy as np

from robotfb.control.base import (
    ControllerBase,
    ControllerKernels,
    null_space,
    shared_context,
    task_inertia,
    task_pd_gains,
    task_pd_options,
    task_pd_settings,
)
from robotfb.kernels import kernel

#: ``alpha`` (1/s, for the observer's w), ``Kp``, ``Kd`` (m) and the null-space record ``ns``.
PDParams = namedtuple("PDParams", "alpha Kp Kd ns")


PDGravityOptions = task_pd_options(
    "PDGravityOptions",
    "Options of the task-space PD plus gravity compensation.",
    omega=5.0,
    omega_help="default-gain rate omega, rad/s",
    zeta_help="default-gain damping ratio zeta",
    kp_help="task stiffness per coordinate, N/m (default omega^2 Lambda(q0))",
    kd_help="task damping per coordinate, N s/m (default 2 zeta omega Lambda(q0))",
)


@kernel(inline="always")
def pd_torque(fam, P, W, CP, xd1, xd2, q, qh, qhd, C, tau):
    """``J^T (Kp e + Kd (xd' - J qh')) + G + tau_ns`` into ``tau``."""
    n = q.size
    m = C.e.size
    for r in range(m):
        jv = 0.0
        for c in range(n):
            jv += C.J[r, c] * qhd[c]
        C.rhs[r] = CP.Kp[r] * C.e[r] + CP.Kd[r] * (xd1[r] - jv)
    for i in range(n):
        C.a[i] = 0.0
    fam.bias(P, W, qhd, C.a, C.cw)  # Vm(q, qh') 0 + G = G(q)
    for i in range(n):
        s = 0.0
        for r in range(m):
            s += C.J[r, i] * C.rhs[r]
        tau[i] = s + C.cw[i]
    if CP.ns.on:
        fam.mass(P, W, C.M)
    return null_space(fam, P, W, CP.ns, q, qhd, C, tau)


class PDGravityController(ControllerBase):
    """Task-space PD + gravity compensation J^T(Kp e + Kd (xd' - J qh')) + G (Takegaki-Arimoto)."""

    name = "pd-gravity"
    description = "task-space PD + gravity compensation, J^T (Kp e + Kd (xd' - J qh')) + G"
    Options = PDGravityOptions
    kernels = ControllerKernels(shared_context, pd_torque)

    def __init__(self, options: PDGravityOptions | None = None, context: Any = None) -> None:
        o = self._setup(options, context)
        lam = np.diag(task_inertia(self.model, self.q0)).copy()  # diag Lambda(q0)
        self.Kp, self.Kd = task_pd_gains(o, self.m, lam)
        self.params = PDParams(float(self.gains.alpha), self.Kp, self.Kd, self._null())

    def describe(self) -> dict[str, Any]:
        """Settings: the gains and how they were set."""
        return {
            "law": "J^T (Kp e + Kd (xd' - J qh')) + G(q)",
            **task_pd_settings(self, "N/m", "N s/m", " x diag Lambda(q0)"),
            **super().describe(),
        }
