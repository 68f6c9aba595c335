"""Observer plugins that fail in each way a plugin can (tests/test_hostile_plugins.py): their
constructor raises, their Python step raises, their kernel raises, has a wrong signature or
allocates. Each subclasses the built-in dirty-derivative observer, so the rest is valid."""

from __future__ import annotations

import numpy as np

from robotfb.kernels import ObserverKernels, kernel
from robotfb.observers.base import init_at_reading
from robotfb.observers.dirty_derivative import DirtyDerivativeObserver


class CtorRaises(DirtyDerivativeObserver):
    """Raises in its constructor."""

    def __init__(self, options=None, context=None, **kw):
        raise ZeroDivisionError("the plugin divided by zero")


class StepRaises(DirtyDerivativeObserver):
    """A Python observer (no kernels) whose step raises."""

    kernels = None

    def init(self, q_meas, qh0, aux0):
        return np.concatenate([q_meas, np.zeros_like(q_meas)])

    def step(self, state, inp):
        raise KeyError("no such joint")


@kernel(cache=False)
def _raising(P, st, inp, qh, qhd, work):
    raise ValueError("kernel refused the reading")


@kernel(cache=False)
def _wrong_signature(P, st):
    st[0] = 1.0


@kernel(cache=False)
def _allocating(P, st, inp, qh, qhd, work):
    tmp = np.zeros(inp.q.size)
    qhd[:] = tmp


class KernelRaises(DirtyDerivativeObserver):
    """Its compiled step raises."""

    kernels = ObserverKernels(init_at_reading, _raising)


class WrongSignature(DirtyDerivativeObserver):
    """Its compiled step takes two arguments, not six."""

    kernels = ObserverKernels(init_at_reading, _wrong_signature)


class Allocates(DirtyDerivativeObserver):
    """Its compiled step allocates (refused by kernels compiled without reference counting)."""

    kernels = ObserverKernels(init_at_reading, _allocating)
