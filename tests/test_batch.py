"""Running many runs (robotfb.sim.batch.run_many): errors in place, every result with its
configuration, the same bits as one run at a time."""

import numpy as np
import pytest

from robotfb.config import RunConfig
from robotfb.errors import ConfigError
from robotfb.sim.batch import run_many, shared_driver, simulate_batch
from robotfb.sim.build import build
from robotfb.sim.result import SimResult
from robotfb.sim.simulate import simulate

SHORT = {"simulation": {"duration": 0.3}}


def test_errors_take_the_place_of_their_runs():
    runs = [SHORT, {"gains": {"Kc": -1}}, {"initial": {"q0": [0.4, 0.0]}, **SHORT}]
    out = run_many(runs, workers=1)
    assert isinstance(out[0], SimResult) and out[0].completed
    assert isinstance(out[1], ConfigError) and "Kc" in str(out[1])
    assert isinstance(out[2], ConfigError) and "singular" in str(out[2])
    with pytest.raises(ConfigError, match="Kc"):
        simulate_batch(runs[:2])


def test_every_result_carries_its_configuration(tmp_path):
    runs = [{**SHORT, "gains": {"Kc": kc}} for kc in (5.0, 7.0)]
    out = run_many(runs, workers=2)
    assert [r.config["gains"]["Kc"] for r in out] == [5.0, 7.0]
    assert all(r.config["simulation"]["duration"] == 0.3 for r in out)
    path = out[1].save(tmp_path / "r.npz")
    assert SimResult.load(path).config["gains"]["Kc"] == 7.0


def test_a_built_setup_runs_as_it_is_and_equals_one_run():
    setup = build(RunConfig.model_validate({**SHORT, "sensing": {"noise_std": 1e-4, "seed": 4}}))
    (many,) = run_many([setup])
    one = simulate({**SHORT, "sensing": {"noise_std": 1e-4, "seed": 4}})
    for k in ("q", "dq", "qh", "dqh", "tau"):
        np.testing.assert_array_equal(getattr(many, k), getattr(one, k))
    assert many.config == one.config


def test_the_python_loop_runs_are_in_the_batch_too():
    runs = [{**SHORT, "simulation": {"duration": 0.05, "engine": "reference"}}, SHORT]
    out = run_many(runs, workers=1)
    assert out[0].settings["engine"] == "reference (Python loop)"
    assert out[1].settings["engine"] == "fast (compiled)"
    assert out[0].config["simulation"]["engine"] == "reference"


def test_a_batch_of_several_observers_shares_one_bound_driver_with_the_same_bits():
    noisy = {**SHORT, "sensing": {"noise_std": 1e-4, "seed": 5}}
    runs = [{**noisy, "observer": {"name": o}} for o in ("model-free", "high-gain", "kalman")]
    setups = [build(RunConfig.model_validate(r)) for r in runs]
    assert shared_driver(setups) and not shared_driver(setups[:1] * 2)
    # slower samples that would cost more than the drivers saved: each observer its own
    long = {"simulation": {"duration": 5000.0}}  # 5e6 samples a run: 10 s more bound
    assert not shared_driver(
        [build(RunConfig.model_validate({**long, "observer": {"name": o}}))
         for o in ("model-free", "high-gain")]
    )  # fmt: skip
    many = run_many(runs, workers=2)
    for r, got in zip(runs, many, strict=True):
        assert got.settings["fast path driver"].startswith("bound kernels")
        one = simulate(r)  # a single run: the observer's own inlined driver
        assert "fast path driver" not in one.settings
        for k in ("q", "dq", "qh", "dqh", "tau"):
            np.testing.assert_array_equal(getattr(got, k), getattr(one, k))


def test_the_runs_of_a_batch_share_their_robots_and_give_the_bits_of_runs_alone():
    from robotfb.sim.build import BuildCache

    runs = [{**SHORT, "gains": {"Kc": kc}, "model": {"p6": 1.2}} for kc in (5.0, 8.0)]
    cache = BuildCache()
    setups = [build(RunConfig.model_validate(r), cache=cache) for r in runs]
    a, b = (s.blocks for s in setups)
    assert a.plant is b.plant and a.model is b.model  # built once ...
    assert a.plant is not a.model  # ... per place: the plant and the model stay apart
    assert len(cache.robots) == 2
    many = run_many(runs, workers=1, cache=cache)
    for r, res in zip(runs, many, strict=True):
        alone = simulate(r)
        for k in ("q", "dq", "qh", "dqh", "tau", "e"):
            assert np.array_equal(getattr(res, k), getattr(alone, k))
        assert res.settings["robot parameters"] == alone.settings["robot parameters"]


def test_a_robot_that_fails_to_build_is_not_kept_and_each_run_gets_its_error():
    from robotfb.sim.build import BuildCache

    cache = BuildCache()
    bad = {**SHORT, "robot": {"name": "planar2", "l1": -1.0}}
    out = run_many([bad, bad], workers=1, cache=cache)
    assert all(isinstance(r, ConfigError) and "l1" in str(r) for r in out)
    assert str(out[0]) == str(out[1]) and not cache.robots


def test_a_plugin_robot_with_methods_of_its_own_is_built_per_run():
    from robotfb.robots.planar2 import Planar2
    from robotfb.sim import build as build_mod

    class OptionsOnly(Planar2):  # a plugin that only sets class data: shared
        description = "planar2 under another name"

    class OwnMethod(Planar2):  # a method of its own (it may keep state): not shared
        def default_q0(self):
            return super().default_q0()

    assert build_mod._shareable(Planar2) and build_mod._shareable(OptionsOnly)
    assert not build_mod._shareable(OwnMethod)


def test_one_thread_runs_inline_only_where_ctrl_c_cannot_reach_a_run():
    import signal
    import threading

    from robotfb.sim import batch

    assert not batch._inline(2) and not batch._inline(None)
    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        assert not batch._inline(1)  # the main thread, Ctrl-C live: the pool, as before
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # a sweep's worker process
        assert batch._inline(1)
    finally:
        signal.signal(signal.SIGINT, old)
    seen = []
    t = threading.Thread(target=lambda: seen.append(batch._inline(1)))
    t.start()
    t.join()
    assert seen == [True]


def test_a_batch_in_several_calls_keeps_its_last_trajectory_grid(monkeypatch):
    from robotfb.sim import engine
    from robotfb.sim.build import BuildCache

    made = []
    grid = engine.reference_grid
    monkeypatch.setattr(engine, "reference_grid", lambda *a: made.append(1) or grid(*a))
    cache = BuildCache()
    runs = [{**SHORT, "gains": {"Kc": kc}} for kc in (5.0, 6.0, 7.0)]
    first = run_many(runs[:2], workers=1, cache=cache) + run_many(runs[2:], workers=1, cache=cache)
    assert len(made) == 1 and len(cache.grids) == 1  # one grid for the three runs
    other = run_many([{**SHORT, "trajectory": {"name": "paper", "omega": [0.3, 0.2]}}], cache=cache)
    assert len(made) == 2 and len(cache.grids) == 1  # another trajectory: the last one kept
    alone = run_many(runs, workers=1)
    for a, b in zip(first, alone, strict=True):
        assert np.array_equal(a.q, b.q) and np.array_equal(a.tau, b.tau)
    assert other[0].completed
