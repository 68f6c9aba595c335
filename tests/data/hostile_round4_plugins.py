"""Plugins of two kinds in one module that fail in the ways round 4 found (issue 25;
tests/test_hostile_round4.py): ``sys.exit`` in a constructor or a step, a step returning the
wrong shape or None, a trajectory whose derivatives raise, exit or have the wrong shape, and a
constructor failing inside its base class. The module holds observers and trajectories both,
so a failure must be told apart by the class that raised, not by the module."""

from __future__ import annotations

import sys

import numpy as np

from robotfb.observers.dirty_derivative import DirtyDerivativeObserver
from robotfb.trajectories.paper import PaperTrajectory


class _PythonObserver(DirtyDerivativeObserver):
    """A Python observer (no kernels): state [qh; qh']."""

    kernels = None

    def init(self, q_meas, qh0, aux0):
        return np.concatenate([q_meas, np.zeros_like(q_meas)])

    def step(self, state, inp):
        n = state.size // 2
        return state, state[:n], state[n:]


class StepExits(_PythonObserver):
    """Its step ends the process with status 0."""

    def step(self, state, inp):
        sys.exit(0)


class CtorExits(DirtyDerivativeObserver):
    """Its constructor ends the process with status 0."""

    def __init__(self, options=None, context=None, **kw):
        sys.exit(0)


class WrongShape(_PythonObserver):
    """Its step returns estimates of 5 joints."""

    def step(self, state, inp):
        return state, np.zeros(5), np.zeros(5)


class ReturnsNone(_PythonObserver):
    """Its step returns nothing."""

    def step(self, state, inp):
        return None


class TwoValues(_PythonObserver):
    """Its step returns two values, not three."""

    def step(self, state, inp):
        return state, state


class ReadOnlyName(DirtyDerivativeObserver):
    """Its ``name`` cannot be set: the base class's constructor fails."""

    @property
    def name(self):
        return "read-only"


class TrajRaises(PaperTrajectory):
    """Its derivatives raise past t = 0.01 s."""

    def derivatives(self, t, order=2):
        if np.max(np.asarray(t, float)) > 0.01:
            raise ArithmeticError("the trajectory overflowed")
        return super().derivatives(t, order)


class TrajExits(PaperTrajectory):
    """Its derivatives end the process."""

    def derivatives(self, t, order=2):
        raise SystemExit(0)


class TrajDoubled(PaperTrajectory):
    """Its derivatives have 4 rows for a 2-D task."""

    def derivatives(self, t, order=2):
        out = super().derivatives(t, order)
        return tuple(np.concatenate([np.atleast_2d(o), np.atleast_2d(o)]) for o in out)


class TrajTwoArrays(PaperTrajectory):
    """Its derivatives return (xd, xd') only."""

    def derivatives(self, t, order=2):
        return super().derivatives(t, order)[:2]


class TrajCtorRaises(PaperTrajectory):
    """Its constructor raises."""

    def __init__(self, options=None, context=None, **kw):
        raise LookupError("no such waypoint table")
