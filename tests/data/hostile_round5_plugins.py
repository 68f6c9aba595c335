"""Plugins that are wrong in the ways hostile round 5 tries (issue 25;
tests/test_hostile_round5.py): an entry point naming a number, a function or a class of
another kind; a step that prints to stdout (under ``--json``, stdout is the JSON document);
a step that returns NaN estimates; a step that ends the process with ``os._exit``."""

from __future__ import annotations

import os

import numpy as np
from hostile_round4_plugins import _PythonObserver  # tests/data is on sys.path with this module

from robotfb.trajectories.paper import PaperTrajectory

#: an entry point naming this is not a plugin class
NOT_A_CLASS = 5


def factory(options=None, context=None):
    """A function, not a class: returns nothing."""
    return None


class Chatty(_PythonObserver):
    """Prints a line to stdout at every step (as a debugging plugin would)."""

    def step(self, state, inp):
        print("chatty plugin: step")
        return super().step(state, inp)


class ChattyCtor(_PythonObserver):
    """Prints a line to stdout when it is built."""

    def __init__(self, *args, **kwargs):
        print("chatty plugin: built")
        super().__init__(*args, **kwargs)


class NanEstimates(_PythonObserver):
    """Its estimates are NaN from the first step."""

    def step(self, state, inp):
        n = state.size // 2
        return state, np.full(n, np.nan), np.full(n, np.nan)


class HardExit(_PythonObserver):
    """Ends its process at once (``os._exit``), no exception, no cleanup."""

    def step(self, state, inp):
        os._exit(7)


class Trajectory(PaperTrajectory):
    """A trajectory class, registered as an observer by mistake."""
