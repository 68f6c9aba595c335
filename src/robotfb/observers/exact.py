"""The true joint velocity (full-state feedback): the ideal reference row of a comparison.

Not realisable on a robot without velocity sensors; it reads the plant's velocity, which only
the simulator knows. ``qh`` is the encoder reading (qt = 0 for the controller).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict

from robotfb.control.gains import Gains
from robotfb.control.task_space import TaskContext
from robotfb.observers.base import Array, ObserverBase


class ExactOptions(BaseModel):
    """No options."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class ExactObserver(ObserverBase):
    """True joint velocity from the simulator (full-state feedback reference)."""

    description = "true joint velocity (full-state feedback reference, not realisable)"
    Options = ExactOptions
    estimates_position = False

    def __init__(
        self, n: int, dt: float, gains: Gains, options: ExactOptions | None = None, **kw: Any
    ) -> None:
        self._setup(n, dt, options, kw)
        self.name = "exact"

    def init(self, q_meas: Array, qh0: Array, aux0: Array) -> Array:
        """No state."""
        return np.zeros(0)

    def step(self, state: Array, q_meas: Array, ctx: TaskContext) -> tuple[Array, Array, Array]:
        """``(state, q_meas, true q')``."""
        if ctx.true_dq is None:
            raise ValueError("the exact observer needs the simulator's true velocity")
        return state, q_meas, np.array(ctx.true_dq, dtype=float)

    def describe(self) -> dict[str, Any]:
        """Settings for the table."""
        return {"source": "plant state"}
