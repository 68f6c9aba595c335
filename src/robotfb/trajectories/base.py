"""The Trajectory protocol: a desired task position and its analytic derivatives."""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]


@runtime_checkable
class Trajectory(Protocol):
    """Desired end-effector motion ``x_d(t)``; immutable.

    ``derivatives(t, order)`` returns ``(x_d, x_d', ..., x_d^(order))``; for a scalar ``t`` each
    has shape (n,), for an array ``t`` of shape (m,) each has shape (n, m). Units: m, m/s, ...
    """

    name: str
    n: int

    def derivatives(self, t: ArrayLike, order: int = 2) -> tuple[Array, ...]:
        """``x_d`` and its time derivatives up to ``order`` (at least 3 supported)."""
        ...

    def describe(self) -> dict[str, Any]:
        """Parameters for the settings table."""
        ...


class TrajectoryBase:
    """The optional features a trajectory may have, declared with their defaults.

    A trajectory class is constructed as ``cls(options, context)``: ``context`` (a
    :class:`~robotfb.context.BuildContext`) gives ``x0``, the initial task position, to
    trajectories defined relative to it.
    """

    name: str = "trajectory"
    n: int = 0
    #: the pydantic model of the trajectory's options, and the validated options
    Options: Any = None
    options: Any = None
    #: the initial task position the trajectory is relative to, or None
    x0: Array | None = None
