"""Khalil's high-gain observer, per joint, model-free form with an optional model term.

Continuous time (Khalil & Praly, "High-gain observers in nonlinear feedback control",
Int. J. Robust Nonlinear Control 24, 2014; Khalil, *Nonlinear Systems*, 3rd ed., Sec. 14.5)::

    qh' = vh + (a1 / eps) qt
    vh' = (a2 / eps^2) qt  [+ M^{-1}(q) (tau - Vm(q, vh) vh - G(q) - Fd vh)  if model_based]

with ``qt = q - qh``; the poles are the roots of ``s^2 + a1 s + a2`` scaled by ``1/eps``
(``a1 = 2, a2 = 1``: a double pole at ``-1/eps``). The velocity estimate is ``vh``.

Discretisation at the sample period: forward Euler from the current measurement,
``qh+ = qh + dt (vh + a1/eps qt)``, ``vh+ = vh + dt (a2/eps^2 qt [+ model term])``; it is exact
for constant-velocity motion (no lag bias) and stable while ``dt / eps`` is small
(``eps >= 2.5 dt`` is required here). The model term uses the torque applied over the previous
sample.
"""

from __future__ import annotations

from collections import namedtuple
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from robotfb.context import BuildContext
from robotfb.kernels import ObserverKernels, kernel
from robotfb.observers.base import KernelObserver, init_given

#: ``dt`` (s), ``k1 = a1 / eps`` (1/s), ``k2 = a2 / eps^2`` (1/s^2), ``model_based``.
HighGainParams = namedtuple("HighGainParams", "dt k1 k2 model_based")


class HighGainOptions(BaseModel):
    """Options of the high-gain observer (defaults tuned for planar2 at 1 kHz)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    eps: float = Field(0.01, gt=0, description="small parameter eps, s (poles at -1/eps)")
    a1: float = Field(2.0, gt=0, description="coefficient a1 (s^2 + a1 s + a2 Hurwitz)")
    a2: float = Field(1.0, gt=0, description="coefficient a2")
    model_based: bool = Field(False, description="add the model's acceleration to vh'")
    start: Literal["given", "at-rest"] | None = Field(
        None,
        description="initial state: given (qh0, vh0) or at-rest (qh(0) = q(0), vh(0) = 0); "
        "unset: [initial] observer_init",
    )
    qh0: float | tuple[float, ...] | None = Field(
        None, description="qh(0), rad (scalar or per joint); unset: [initial] qh0 (default 0)"
    )
    vh0: float | tuple[float, ...] | None = Field(
        None, description="vh(0), rad/s (scalar or per joint); unset: [initial] y0 (default 0)"
    )


@kernel
def step(P, st, inp, qh, qhd, work):
    """Forward Euler from the current measurement; the model term is ``inp.acc``, the model's
    acceleration at ``(q, vh)`` under the previous torque."""
    n = inp.q.size
    for i in range(n):
        qt = inp.q[i] - st[i]
        qh[i] = st[i]
        qhd[i] = st[n + i]
        acc = P.k2 * qt
        if P.model_based:
            acc = acc + inp.acc[i]
        st[i] = st[i] + P.dt * (st[n + i] + P.k1 * qt)
        st[n + i] = st[n + i] + P.dt * acc


class HighGainObserver(KernelObserver):
    """Khalil's high-gain observer per joint (Khalil & Praly 2014), optional model term."""

    description = "Khalil high-gain observer: qh' = vh + a1/eps qt, vh' = a2/eps^2 qt"
    Options = HighGainOptions
    estimates_position = True
    kernels = ObserverKernels(init_given, step)
    aux_option = "vh0"  # the option holding the auxiliary initial state

    def __init__(
        self, options: HighGainOptions | None = None, context: BuildContext | None = None, **kw: Any
    ) -> None:
        o = self._setup(context, options, kw)
        n, dt = self.n, self.dt
        model = context.model
        if o.eps < 2.5 * dt:
            raise ValueError(
                f"eps = {o.eps:g} s is too small for dt = {dt:g} s (need eps >= 2.5 dt)"
            )
        if o.model_based and model is None:
            raise ValueError("model_based = true needs the controller's robot model")
        self.name = "high-gain"
        self.params = HighGainParams(self.dt, o.a1 / o.eps, o.a2 / o.eps**2, bool(o.model_based))
        self.inputs = frozenset({"model_acceleration"}) if o.model_based else frozenset()
        self.state_size = 2 * n

    def describe(self) -> dict[str, Any]:
        """Settings for the table."""
        o = self.options
        return {
            "eps [s]": o.eps,
            "a1": o.a1,
            "a2": o.a2,
            "model_based": o.model_based,
            "discretization": "forward Euler",
        }
