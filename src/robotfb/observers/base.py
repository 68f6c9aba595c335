"""The Observer protocol.

An observer is an immutable description built for a number of joints ``n``, a sample period
``dt`` (s) and the run's gains. Its state is a flat float array that the simulation loop owns and
passes in and gets back (components hold no run state)::

    state = observer.init(q_meas0, qh0, aux0)
    state, qh, qh_dot = observer.step(state, inp)

``step`` returns the estimates valid at the current sample (used by the controller now) and the
state for the next sample. ``inp`` is an :data:`robotfb.kernels.ObserverInput`: the measured q,
the controller's ``w = J^{-1}(xd' + alpha e)`` (the paper's observer (25) needs it), the previous
torque, and, only for an observer that declares them in ``inputs``, the plant's true velocity
(``"true_velocity"``) or the model's acceleration (``"model_acceleration"``); undeclared inputs
are NaN. Observers that do not estimate q return ``qh = q_meas`` (so ``qt = 0`` for the
controller).

An observer with compiled kernels (``kernels``: an :data:`robotfb.kernels.ObserverKernels`
over its ``params`` record) runs on the compiled driver; :class:`KernelObserver` gives such an
observer its Python ``init`` and ``step``, which call the same kernels. An observer with only
Python methods runs on the generic Python loop.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from robotfb.kernels import ObserverInput, kernel

Array = NDArray[np.float64]


@kernel
def init_given(P, q0, qh0, aux0, st):
    """Observer state ``[qh; aux]`` from the given ``qh(0)`` (rad) and auxiliary state
    ``aux(0)`` (the model-free observer's y(0), the high-gain observer's vh(0), rad/s)."""
    n = q0.size
    for i in range(n):
        st[i] = qh0[i]
        st[n + i] = aux0[i]


@kernel
def init_at_reading(P, q0, qh0, aux0, st):
    """Observer state ``[q(0); 0; ...]``: the first reading, every further block (velocity,
    acceleration, ...) at rest."""
    n = q0.size
    for i in range(st.size):
        st[i] = q0[i] if i < n else 0.0


@kernel(inline="always")
def predict_correct(F, G, K, with_input, st, inp, qh, qhd, work):
    """One sample of a per-joint linear observer on the state ``z = [z0; z1; ...]`` (m blocks
    of n, row-major): predict ``z- = F z (+ G u)`` with ``u`` the previous torque when
    ``with_input``, correct ``z = z- + K (q - z-[0])`` with the reading; ``qh = z0``,
    ``qh' = z1`` of this sample. ``work`` holds m floats."""
    n = inp.q.size
    m = K.size
    for i in range(n):
        for r in range(m):
            acc = 0.0
            for c in range(m):
                acc += F[r, c] * st[c * n + i]
            if with_input:
                acc += G[r] * inp.tau_prev[i]
            work[r] = acc
        innov = inp.q[i] - work[0]
        for r in range(m):
            st[r * n + i] = work[r] + K[r] * innov
        qh[i] = st[i]
        qhd[i] = st[n + i]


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

    def step(self, state: Array, inp: ObserverInput) -> tuple[Array, Array, Array]:
        """One sample: ``(next_state, qh, qh_dot)``; ``qh`` in rad, ``qh_dot`` in rad/s."""
        ...

    def describe(self) -> dict[str, Any]:
        """Parameters for the settings table."""
        ...


def observer_input(
    q: Array,
    w: Array | None = None,
    tau_prev: Array | None = None,
    dq_true: Array | None = None,
    acc: Array | None = None,
) -> ObserverInput:
    """An :data:`~robotfb.kernels.ObserverInput` with NaN for what is not given."""
    q = np.ascontiguousarray(q, dtype=float)
    nan = np.full(q.size, np.nan)

    def arr(a: Array | None) -> Array:
        return nan.copy() if a is None else np.ascontiguousarray(a, dtype=float)

    return ObserverInput(q, arr(w), arr(tau_prev), arr(dq_true), arr(acc))


class ObserverBase:
    """Shared plumbing of the observers: options, sizes, the at-rest start, and the optional
    features an observer may have (declared here with their defaults).

    An observer class is constructed as ``cls(options, context)``: ``context`` (a
    :class:`~robotfb.context.BuildContext`) gives ``n``, ``dt``, the gains, the sensor and
    the controller's model.
    """

    name: str = "observer"
    #: the pydantic model of the observer's options
    Options: Any = None
    options: Any = None
    estimates_position: bool = True
    #: optional inputs the observer reads ("true_velocity", "model_acceleration")
    inputs: frozenset[str] = frozenset()
    #: compiled kernels (:data:`robotfb.kernels.ObserverKernels`) over the ``params`` record,
    #: or None for an observer with Python methods only
    kernels: Any = None
    params: Any = None
    #: scratch floats of the kernel ``step``
    work_size: int = 1
    #: the option holding the auxiliary initial state (e.g. "y0"), or None
    aux_option: str | None = None
    #: the continuous right-hand side kernel, for the reference integration, or None
    rhs_kernel: Any = None

    def setup(self, context: Any, options: Any, kw: dict[str, Any]) -> Any:
        """Store ``n``, ``dt`` (s, from the build context) and the options (built from ``kw``
        when not given); return the options. The first line of an observer's ``__init__``.

        Raises
        ------
        TypeError
            Without a context.
        """
        if context is None:
            raise TypeError(f"{type(self).__name__} needs a BuildContext (n, dt, gains)")
        self.options = options if options is not None else self.Options(**kw)
        self.n, self.dt = context.n, float(context.dt)
        return self.options

    _setup = setup  # the name the built-in observers use

    def at_rest_aux(self, q_meas: Array) -> Array:
        """Auxiliary state for ``observer_init = "at-rest"``: zeros (a zero velocity estimate)."""
        return np.zeros(self.n)


class KernelObserver(ObserverBase):
    """An observer implemented by kernels: ``kernels``, ``params`` (the record),
    ``state_size`` and ``work_size`` (scratch floats of ``step``) define it."""

    state_size: int = 0

    def init(self, q_meas: Array, qh0: Array, aux0: Array) -> Array:
        """Initial state from the first reading, ``qh(0)`` (rad) and the auxiliary state."""
        st = np.zeros(self.state_size)
        f = np.ascontiguousarray
        self.kernels.init(self.params, f(q_meas, float), f(qh0, float), f(aux0, float), st)
        return st

    def step(self, state: Array, inp: ObserverInput) -> tuple[Array, Array, Array]:
        """Estimates at this sample and the state at the next one (the kernel's arithmetic)."""
        st = np.array(state, dtype=float)
        qh, qhd = np.empty(self.n), np.empty(self.n)
        self.kernels.step(self.params, st, inp, qh, qhd, np.empty(self.work_size))
        return st, qh, qhd
