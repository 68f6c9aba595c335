"""Which engine a run takes is decided in one place, robotfb.sim.engine.compiled."""

import numpy as np
import pytest

from robotfb.config import RunConfig
from robotfb.context import BuildContext
from robotfb.errors import ConfigError
from robotfb.observers.levant import LevantObserver
from robotfb.sim import engine
from robotfb.sim.build import build


class PythonLevant(LevantObserver):  # a plugin with Python methods only
    kernels = None

    def init(self, q_meas, qh0, aux0):
        return np.zeros(2 * self.n)

    def step(self, state, inp):
        return state, inp.q, np.zeros(self.n)


def setup_with(engine_name, python_observer=False):
    s = build(RunConfig.model_validate({"simulation": {"engine": engine_name}}))
    if python_observer:
        obs = PythonLevant(None, BuildContext(2, 1e-3, s.blocks.gains))
        object.__setattr__(s.blocks, "observer", obs)
    return s


def test_auto_and_fast_compile_a_run_whose_blocks_have_kernels():
    assert engine.compiled(setup_with("auto")) and engine.compiled(setup_with("fast"))
    assert not engine.compiled(setup_with("reference"))


def test_a_block_without_kernels_takes_the_python_loop_or_is_refused_by_fast():
    assert not engine.compiled(setup_with("auto", python_observer=True))
    assert engine.unsupported(setup_with("auto", True)) == (
        "observer 'levant' has no compiled kernels"
    )
    with pytest.raises(ConfigError, match=r'engine\] "fast" is not available: observer'):
        engine.compiled(setup_with("fast", python_observer=True))
