"""Filtered backward difference ("dirty derivative") of the encoder reading.

The continuous filter is ``v = b s / (s + b) q``. At the sample period ``dt`` its pole is mapped
exactly, ``a = exp(-b dt)``, and the derivative is the backward difference::

    v_k = a v_{k-1} + (1 - a) (q_k - q_{k-1}) / dt

i.e. the exact (zero-order-hold) discretisation of the low-pass ``b / (s + b)`` driven by the
backward difference, which is exact for constant-velocity motion. A standard industrial
velocity estimate (e.g. Astrom & Murray, *Feedback Systems*, 2nd ed., Sec. 11.5; Siciliano et
al., *Robotics*, Sec. 8.5). It does not estimate q: ``qh = q`` (qt = 0 for the controller).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from robotfb.control.gains import Gains
from robotfb.control.task_space import TaskContext
from robotfb.observers.base import Array, ObserverBase


class DirtyDerivativeOptions(BaseModel):
    """Options of the filtered derivative (default tuned for planar2 at 1 kHz)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    bandwidth: float = Field(100.0, gt=0, description="filter bandwidth b, rad/s")


class DirtyDerivativeObserver(ObserverBase):
    """Filtered backward difference v = b s/(s + b) q, pole exp(-b dt) exact."""

    description = "filtered backward difference b s/(s+b), exact pole exp(-b dt)"
    Options = DirtyDerivativeOptions
    estimates_position = False

    def __init__(
        self,
        n: int,
        dt: float,
        gains: Gains,
        options: DirtyDerivativeOptions | None = None,
        **kw: Any,
    ) -> None:
        self._setup(n, dt, options, kw)
        self.name = "dirty-derivative"
        self._a = math.exp(-self.options.bandwidth * dt)

    def init(self, q_meas: Array, qh0: Array, aux0: Array) -> Array:
        """State ``[q_prev; v]``: the first reading and ``v(0) = 0``."""
        return np.concatenate([np.asarray(q_meas, float), np.zeros(self.n)])

    def step(self, state: Array, q_meas: Array, ctx: TaskContext) -> tuple[Array, Array, Array]:
        """Estimates at this sample; the state keeps the reading and the estimate."""
        n = self.n
        q_prev, v = state[:n], state[n:]
        v_new = self._a * v + (1.0 - self._a) * (q_meas - q_prev) / self.dt
        return np.concatenate([q_meas, v_new]), q_meas, v_new

    def describe(self) -> dict[str, Any]:
        """Settings for the table."""
        return {"bandwidth [rad/s]": self.options.bandwidth, "pole": self._a}
