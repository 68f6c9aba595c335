"""Task-space computed torque (inverse dynamics) with PD on the task error, with the observer's
estimate wherever a velocity is needed::

    a   = J^+(q) (xd'' + Kd (xd' - J qh') + Kp e - Jdot(q, qh') qh')
    tau = M(q) a + Vm(q, qh') qh' + Fd qh' + G(q) + tau_ns

(Khatib, "A unified approach for motion and force control of robot manipulators: the
operational space formulation", IEEE J. Robot. Autom. 3(1), 1987; Siciliano et al., *Robotics*,
Springer 2009, Sec. 8.6.2, eqs. (8.114)-(8.118)). With exact velocities and model the task error
obeys ``e'' + Kd e' + Kp e = 0``. ``J^+`` is the model's ``solve`` (J^{-1}, or its damped
pseudo-inverse for a redundant arm); tau_ns is the null-space term of
:mod:`robotfb.control.base`.

Default gains (not in any paper; shown in the settings): ``Kp = omega^2``, ``Kd = 2 zeta omega``
(1/s^2, 1/s) on every task coordinate, omega = 10 rad/s, zeta = 1 (critically damped).
"""

from __future__ import annotations

from collections import namedtuple
from typing import Any

from robotfb.control.base import (
    ControllerBase,
    ControllerKernels,
    null_space,
    shared_context,
    task_pd_gains,
    task_pd_options,
    task_pd_settings,
)
from robotfb.kernels import kernel

#: ``alpha`` (1/s, for the observer's w), ``Kp`` (m, 1/s^2), ``Kd`` (m, 1/s), ``ns``.
CTParams = namedtuple("CTParams", "alpha Kp Kd ns")


ComputedTorqueOptions = task_pd_options(
    "ComputedTorqueOptions",
    "Options of the task-space computed torque.",
    omega=10.0,
    omega_help="task error bandwidth omega, rad/s",
    zeta_help="task error damping ratio zeta",
    kp_help="task stiffness per coordinate, 1/s^2 (default omega^2)",
    kd_help="task damping per coordinate, 1/s (default 2 zeta omega)",
)


@kernel(inline="always")
def ct_torque(fam, P, W, CP, xd1, xd2, q, qh, qhd, C, tau):
    """``M J^+(xd'' + Kd (xd' - J qh') + Kp e - Jdot qh') + Vm qh' + Fd qh' + G + tau_ns``."""
    n = q.size
    m = C.e.size
    fam.jdot_w(P, W, qhd, qhd, C.jd)  # Jdot(q, qh') qh'
    for r in range(m):
        jv = 0.0
        for c in range(n):
            jv += C.J[r, c] * qhd[c]
        C.rhs[r] = xd2[r] + CP.Kd[r] * (xd1[r] - jv) + CP.Kp[r] * C.e[r] - C.jd[r]
    ok = fam.solve(P, W, C.J, C.rhs, C.a)
    fam.mass(P, W, C.M)
    fam.bias(P, W, qhd, qhd, C.cw)  # Vm(q, qh') qh' + G
    fam.friction(P, qhd, C.fq)
    for i in range(n):
        u = 0.0
        for c in range(n):
            u += C.M[i, c] * C.a[c]
        tau[i] = u + C.cw[i] + C.fq[i]
    if not null_space(fam, P, W, CP.ns, q, qhd, C, tau):
        ok = False
    return ok


class ComputedTorqueController(ControllerBase):
    """Task-space computed torque M J^+(xd'' + Kd e' + Kp e - Jdot qh') + Vm qh' + Fd qh' + G."""

    name = "computed-torque"
    description = "task-space computed torque / inverse dynamics with PD on e (Khatib 1987)"
    Options = ComputedTorqueOptions
    kernels = ControllerKernels(shared_context, ct_torque)

    def __init__(self, options: ComputedTorqueOptions | None = None, context: Any = None) -> None:
        o = self._setup(options, context)
        self.Kp, self.Kd = task_pd_gains(o, self.m)
        self.params = CTParams(float(self.gains.alpha), self.Kp, self.Kd, self._null())

    def describe(self) -> dict[str, Any]:
        """Settings: the gains and how they were set."""
        return {
            "law": "M J^+ (xd'' + Kd (xd' - J qh') + Kp e - Jdot qh') + Vm qh' + Fd qh' + G",
            **task_pd_settings(self, "1/s^2", "1/s"),
            **super().describe(),
        }
