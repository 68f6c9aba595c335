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


def test_after_its_first_chunk_the_driver_is_called_through_its_entry_point(monkeypatch):
    # 3 s at 1 ms: a first chunk of 2000 samples and a second one; the second goes through
    # the entry point learnt from the first, the bits those of numba's dispatcher
    cfg = RunConfig.model_validate({"simulation": {"duration": 3.0}, "sensing": {"seed": 3}})
    engine._ENTRY.clear()
    fast = engine.run_setup(build(cfg), compiled=True)
    assert len(engine._ENTRY) == 1
    calls = []
    entry = engine._entry
    monkeypatch.setattr(
        engine, "_entry", lambda *a: calls.append(entry(*a)) or a[0]
    )  # every chunk through the dispatcher
    slow = engine.run_setup(build(cfg), compiled=True)
    assert len(calls) == 2 and calls[0] is not engine.driver.run_chunk  # it would have been
    for k in ("q", "dq", "qh", "dqh", "tau", "e"):
        assert np.array_equal(getattr(fast, k), getattr(slow, k))
    assert fast.online == slow.online


def test_the_argument_structure_decides_numba_s_type():
    from numba import typeof
    from numba.core.typing.typeof import Purpose

    a = np.zeros((3, 2))
    ro = a.copy()
    ro.flags.writeable = False
    variants = [a, a.T, a[:, :1], ro, np.zeros(3, dtype=np.int64), 1.0, 1, True, (a, 1.0)]
    keys = [engine._struct(v) for v in variants]
    types = [typeof(v, Purpose.argument) for v in variants]
    for i in range(len(variants)):  # different structures, different numba types, and back
        for j in range(len(variants)):
            assert (keys[i] == keys[j]) == (types[i] == types[j]), (i, j)
    assert engine._struct(np.ones((3, 2))) == keys[0]  # the values do not enter
    for bad in ("text", 2**64, object()):
        with pytest.raises(engine._Untyped):
            engine._struct(bad)


def test_a_stand_in_for_the_driver_is_called_for_every_chunk(monkeypatch):
    # entry points are learnt per driver object: a wrapper put in its place (tests, tools)
    # is not bypassed by what the real driver learnt
    cfg = RunConfig.model_validate({"simulation": {"duration": 3.0}})
    engine.run_setup(build(cfg), compiled=True)  # learns the real driver's entry point
    real, calls = engine.driver.run_chunk, []

    def chunk(*args):
        calls.append(args[-1])
        return real(*args)

    monkeypatch.setattr(engine.driver, "run_chunk", chunk)
    res = engine.run_setup(build(cfg), compiled=True)
    assert res.completed and len([k for k in calls if k > 0]) == 2
