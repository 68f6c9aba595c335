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

from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from robotfb.control.gains import Gains
from robotfb.control.task_space import TaskContext
from robotfb.observers.base import Array, ObserverBase
from robotfb.robots.base import Robot


class HighGainOptions(BaseModel):
    """Options of the high-gain observer (defaults tuned for planar2 at 1 kHz)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    eps: float = Field(0.01, gt=0, description="small parameter eps, s (poles at -1/eps)")
    a1: float = Field(2.0, gt=0, description="coefficient a1 (s^2 + a1 s + a2 Hurwitz)")
    a2: float = Field(1.0, gt=0, description="coefficient a2")
    model_based: bool = Field(False, description="add the model's acceleration to vh'")


class HighGainObserver(ObserverBase):
    """Khalil's high-gain observer per joint (Khalil & Praly 2014), optional model term."""

    description = "Khalil high-gain observer: qh' = vh + a1/eps qt, vh' = a2/eps^2 qt"
    Options = HighGainOptions
    estimates_position = True

    def __init__(
        self,
        n: int,
        dt: float,
        gains: Gains,
        options: HighGainOptions | None = None,
        *,
        model: Robot | None = None,
        **kw: Any,
    ) -> None:
        o = self._setup(n, dt, options, kw)
        if o.eps < 2.5 * dt:
            raise ValueError(
                f"eps = {o.eps:g} s is too small for dt = {dt:g} s (need eps >= 2.5 dt)"
            )
        if o.model_based and model is None:
            raise ValueError("model_based = true needs the controller's robot model")
        self.name = "high-gain"
        self._k1, self._k2 = o.a1 / o.eps, o.a2 / o.eps**2
        self._model = model if o.model_based else None

    def init(self, q_meas: Array, qh0: Array, aux0: Array) -> Array:
        """State ``[qh; vh]`` from ``qh(0)`` (rad) and ``vh(0)`` (rad/s)."""
        return np.concatenate([np.asarray(qh0, float), np.asarray(aux0, float)])

    def step(self, state: Array, q_meas: Array, ctx: TaskContext) -> tuple[Array, Array, Array]:
        """Estimates at this sample and the state at the next one."""
        n = self.n
        qh, vh = state[:n], state[n:]
        qt = q_meas - qh
        acc = self._k2 * qt
        if self._model is not None and ctx.tau_prev is not None:
            acc = acc + self._model.forward_dynamics(q_meas, vh, ctx.tau_prev)
        nxt = np.concatenate([qh + self.dt * (vh + self._k1 * qt), vh + self.dt * acc])
        return nxt, qh, vh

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
