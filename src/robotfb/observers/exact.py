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
from robotfb.observers.base import Array


class ExactOptions(BaseModel):
    """No options."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class ExactObserver:
    """True joint velocity from the simulator (full-state feedback reference)."""

    description = "true joint velocity (full-state feedback reference, not realisable)"
    Options = ExactOptions
    estimates_position = False

    def __init__(
        self, n: int, dt: float, gains: Gains, options: ExactOptions | None = None, **kw: Any
    ) -> None:
        self.options = options if options is not None else ExactOptions(**kw)
        self.name = "exact"
        self.n, self.dt = n, float(dt)

    def init(self, q_meas: Array, qh0: Array, aux0: Array) -> Array:
        """No state."""
        return np.zeros(0)

    def at_rest_aux(self, q_meas: Array) -> Array:
        """Unused."""
        return np.zeros(self.n)

    def step(self, state: Array, q_meas: Array, ctx: TaskContext) -> tuple[Array, Array, Array]:
        """``(state, q_meas, true q')``."""
        if ctx.true_dq is None:
            raise ValueError("the exact observer needs the simulator's true velocity")
        return state, q_meas, np.array(ctx.true_dq, dtype=float)

    def describe(self) -> dict[str, Any]:
        """Settings for the table."""
        return {"source": "plant state"}
