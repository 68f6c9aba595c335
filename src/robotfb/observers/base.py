"""The Observer protocol.

An observer is an immutable description built for a number of joints ``n``, a sample period
``dt`` (s) and the run's gains. Its state is a flat float array that the simulation loop owns and
passes in and gets back (components hold no run state)::

    state = observer.init(q_meas0, qh0, aux0)
    state, qh, qh_dot = observer.step(state, q_meas, ctx)

``step`` returns the estimates valid at the current sample (used by the controller now) and the
state for the next sample. ``ctx`` is the controller's :class:`~robotfb.control.TaskContext`
(the paper's observer needs ``J^{-1}(xd' + alpha e)``); observers that do not need it ignore it.
Observers that do not estimate q return ``qh = q_meas`` (so ``qt = 0`` for the controller).
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from robotfb.control.task_space import TaskContext

Array = NDArray[np.float64]


@runtime_checkable
class Observer(Protocol):
    """A discrete-time joint-velocity observer running at the control sample period."""

    name: str
    n: int
    dt: float
    estimates_position: bool

    def init(self, q_meas: Array, qh0: Array, aux0: Array) -> Array:
        """Initial state from the first measurement, initial ``qh`` (rad) and auxiliary state."""
        ...

    def step(self, state: Array, q_meas: Array, ctx: TaskContext) -> tuple[Array, Array, Array]:
        """One sample: ``(next_state, qh, qh_dot)``; ``qh`` in rad, ``qh_dot`` in rad/s."""
        ...

    def describe(self) -> dict[str, Any]:
        """Parameters for the settings table."""
        ...


class ObserverBase:
    """Shared plumbing of the built-in observers: options, sizes, the at-rest start."""

    name: str = "observer"
    Options: Any = None
    estimates_position: bool = True

    def _setup(self, n: int, dt: float, options: Any, kw: dict[str, Any]) -> Any:
        """Store ``n``, ``dt`` and the options (built from ``kw`` when not given)."""
        self.options = options if options is not None else self.Options(**kw)
        self.n, self.dt = n, float(dt)
        return self.options

    def at_rest_aux(self, q_meas: Array) -> Array:
        """Auxiliary state for ``observer_init = "at-rest"``: zeros (a zero velocity estimate)."""
        return np.zeros(self.n)
