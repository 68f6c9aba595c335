"""The true joint velocity (full-state feedback): the ideal reference row of a comparison.

Not realisable on a robot without velocity sensors; it reads the plant's velocity, which only
the simulator knows. ``qh`` is the encoder reading (qt = 0 for the controller).
"""

from __future__ import annotations

from collections import namedtuple
from typing import Any

from pydantic import BaseModel, ConfigDict

from robotfb.context import BuildContext
from robotfb.kernels import ObserverKernels, kernel
from robotfb.observers.base import KernelObserver, init_at_reading

ExactParams = namedtuple("ExactParams", "dt")


class ExactOptions(BaseModel):
    """No options."""

    model_config = ConfigDict(extra="forbid", frozen=True)


@kernel
def step(P, st, inp, qh, qhd, work):
    """``qh`` = the reading, ``qh'`` = the plant's true velocity."""
    for i in range(inp.q.size):
        qh[i] = inp.q[i]
        qhd[i] = inp.dq_true[i]


class ExactObserver(KernelObserver):
    """True joint velocity from the simulator (full-state feedback reference)."""

    description = "true joint velocity (full-state feedback reference, not realisable)"
    Options = ExactOptions
    estimates_position = False
    inputs = frozenset({"true_velocity"})
    kernels = ObserverKernels(init_at_reading, step)

    def __init__(
        self, options: ExactOptions | None = None, context: BuildContext | None = None, **kw: Any
    ) -> None:
        self._setup(context, options, kw)
        self.name = "exact"
        self.params = ExactParams(self.dt)
        self.state_size = 0

    def describe(self) -> dict[str, Any]:
        """Settings for the table."""
        return {"source": "plant state"}
