"""The one driver: the compiled engine against the generic Python loop (the same driver source
interpreted, blocks called one by one), for every registered observer and every option value
of its Options model, ideal and noisy sensing, both robot families; stop rules; the gate; the
chunking, memory and time limits."""

from __future__ import annotations

import json
import typing

import numpy as np
import pytest

from robotfb import registry, simulate
from robotfb.config import RunConfig
from robotfb.context import BuildContext
from robotfb.errors import ConfigError
from robotfb.sim import engine
from robotfb.sim.build import build

URDF = {  # examples/planar2.urdf as the paper's robot (the tree family)
    "name": "urdf",
    "path": "examples/planar2.urdf",
    "q0": [0.4, 0.4],
    "task": "planar",
    "axes": "xz",
    "gravity": [0, 0, -9.8],
}
SERIES = ("t", "q", "dq", "qh", "dqh", "x", "xd", "e", "tau")
NOISY = {"counts_per_rev": 4096, "noise_std": 2e-4, "delay": 2, "seed": 3}


def option_variants(name: str) -> list[dict]:
    """The observer's default options, and each Literal value / flipped bool of its Options."""
    cls = registry.observers.load(name)
    out = [{}]
    for field, info in getattr(cls, "Options").model_fields.items():
        ann = info.annotation
        if typing.get_origin(ann) is typing.Literal:
            out += [{field: v} for v in typing.get_args(ann) if v != info.default]
        elif ann is bool:
            out.append({field: not info.default})
    return out


CASES = [
    {"observer": {"name": name, **opts}}
    for name in registry.observers.names()
    for opts in option_variants(name)
]
CASES += [{**c, "sensing": NOISY} for c in CASES if not c["observer"].get("discretization")]
CASES += [
    {"observer": {"name": "exact"}, "simulation": {"integrator": "euler", "substeps": 3,
                                                   "record_every": 7}},
    {"observer": {"name": "high-gain"}, "actuation": {"torque_limit": [40.0, 15.0]}},
    {"observer": {"name": "kalman"}, "initial": {"observer_init": "at-rest"},
     "model": {"p4": 24.0}},
    {"robot": URDF, "trajectory": {"name": "paper"}},
    {"robot": URDF, "trajectory": {"name": "paper"}, "sensing": NOISY,
     "observer": {"name": "high-gain", "model_based": True}},
]  # fmt: skip


def both(cfg, duration):
    cfg = json.loads(json.dumps(cfg))
    cfg.setdefault("simulation", {})["duration"] = duration
    a = simulate(cfg)
    cfg["simulation"]["engine"] = "reference"
    b = simulate(cfg)
    assert a.settings["engine"] == "fast (compiled)"
    assert b.settings["engine"] == "reference (Python loop)"
    return a, b


def assert_agree(a, b):
    assert a.t.size == b.t.size
    for k in SERIES:
        x, y = getattr(a, k), getattr(b, k)
        scale = max(1.0, float(np.abs(y).max()))
        assert np.abs(x - y).max() <= 1e-9 * scale, (k, np.abs(x - y).max())


@pytest.mark.parametrize("cfg", CASES, ids=lambda c: json.dumps(c)[:70])
def test_engines_agree(cfg):
    a, b = both(cfg, 1.0)
    assert a.completed and b.completed
    assert_agree(a, b)
    assert a.metrics()["max_abs_e"] == pytest.approx(b.metrics()["max_abs_e"], rel=1e-9)


def test_stop_rules_agree():
    for cfg, T in (
        ({"gains": {"Ko1": 1000}, "simulation": {"dt": 0.01}}, 5.0),
        ({"observer": {"name": "kalman"}, "trajectory": {"name": "paper", "center": [0.0, 1.05]}},
         20.0),
    ):  # fmt: skip
        a, b = both(cfg, T)
        assert not a.completed and not b.completed
        assert a.stop_time == b.stop_time
        assert a.stop_cause == b.stop_cause
        assert_agree(a, b)


def test_mass_not_positive_definite_stops_both_engines():
    """p1^2 > p2 p3 makes det M = p2 p3 - p1^2 cos^2 q2 negative near q2 = 0: the plant's
    forward dynamics reports the failed factorisation, on both engines alike."""
    from robotfb.robots.planar2 import Planar2

    out = []
    for eng in ("auto", "reference"):
        s = build(RunConfig.model_validate({"simulation": {"duration": 1.0, "engine": eng}}))
        bad = Planar2()  # the model validation refuses such p1: set it in the kernels' record
        bad.params = bad.params._replace(p1=2.0)
        object.__setattr__(s.blocks, "plant", bad)
        from robotfb.sim.simulate import run

        out.append(run(s))
    a, b = out
    assert not a.completed and not b.completed
    assert "mass matrix M(q) is not positive definite" in a.stop_cause
    assert a.stop_cause == b.stop_cause and a.stop_time == b.stop_time == 0.0


def test_gate_is_has_kernels():
    from robotfb.observers.kalman import KalmanObserver
    from robotfb.sim.simulate import run

    s = build(RunConfig())
    assert engine.unsupported(s) is None

    class PythonOnly(KalmanObserver):  # a plugin with Python methods only
        kernels = None

        def init(self, q_meas, qh0, aux0):
            return np.zeros(2 * self.n)

        def step(self, state, inp):
            return state, inp.q, np.zeros(self.n)

    s = build(RunConfig.model_validate({"simulation": {"engine": "fast", "duration": 0.1}}))
    object.__setattr__(
        s.blocks, "observer", PythonOnly(context=BuildContext(2, 1e-3, s.blocks.gains))
    )
    assert "has no compiled kernels" in engine.unsupported(s)
    with pytest.raises(ConfigError, match=r"\[simulation -> engine\] \"fast\" is not available"):
        run(s)
    object.__setattr__(s, "config", RunConfig.model_validate({"simulation": {"duration": 0.1}}))
    res = run(s)  # engine = "auto": the generic Python loop
    assert res.settings["engine"] == "reference (Python loop)" and res.completed
    np.testing.assert_array_equal(res.dqh, 0.0)


def test_chunked_noise_is_the_sensor_stream():
    s = build(RunConfig.model_validate({"sensing": {"noise_std": 1e-3, "seed": 5}}))
    rng = np.random.default_rng(5)
    draws = np.vstack([rng.normal(0, 1e-3, (r, 2)) for r in (3, 20, 27)])
    sensor = s.blocks.sensor.fresh()
    for k in range(50):
        np.testing.assert_array_equal(sensor.read(np.zeros(2)), draws[k])


def test_chunk_boundaries_do_not_change_the_run(monkeypatch):
    from robotfb.sim import driver

    a = simulate({"sensing": NOISY, "simulation": {"duration": 2.0}})
    monkeypatch.setattr(driver, "chunk_rows", lambda rate, left: min(left, 137))
    b = simulate({"sensing": NOISY, "simulation": {"duration": 2.0}})
    for k in SERIES:
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k))


def test_metrics_from_every_sample_with_record_every():
    a = simulate({"simulation": {"duration": 3.0}})
    b = simulate({"simulation": {"duration": 3.0, "record_every": 7}})
    ma, mb = a.metrics(), b.metrics()
    assert b.t.size == 3000 // 7 + 1
    for k in ("max_abs_e", "final_abs_e", "max_abs_qt", "rms_tau", "rms_velocity_error",
              "tau_tv_per_s", "samples", "simulated_time"):  # fmt: skip
        assert mb[k] == pytest.approx(ma[k], rel=1e-12), k
    assert mb["simulated_time"] == pytest.approx(3.0)
    # the online metrics equal those of the full series
    e = np.linalg.norm(a.e, axis=1)
    assert ma["tail_window"] == 1.5  # half of the 3 s run
    assert ma["rms_abs_e_tail"] == pytest.approx(np.sqrt(np.mean(e[a.t >= 3.0 - 1.5] ** 2)))
    assert ma["final_abs_e"] == pytest.approx(e[-1], rel=1e-14)


def test_series_decimated_to_a_bound(monkeypatch):
    from robotfb.sim import driver

    monkeypatch.setattr(driver, "MAX_RECORDED", 100)
    r = simulate({"simulation": {"duration": 1.0}})
    assert r.t.size <= 100
    assert any("raised to keep at most 100 rows" in k for k in r.settings)
    assert r.metrics()["samples"] == 1001


def test_absurd_runs_are_refused_up_front():
    with pytest.raises(ConfigError, match=r"plant steps: at least .* h on this engine"):
        simulate({"simulation": {"substeps": 100_000_000}})
    with pytest.raises(ConfigError, match=r"\[sensing -> delay\] 5000 samples is longer"):
        simulate({"sensing": {"delay": 5000}, "simulation": {"duration": 1.0}})


def test_delay_ring_buffer_is_a_shift():
    a = simulate({"simulation": {"duration": 1.0}, "observer": {"name": "exact"}})
    b = simulate({"simulation": {"duration": 1.0}, "observer": {"name": "exact"},
                  "sensing": {"delay": 3}})  # fmt: skip
    # the controller of b sees q of 3 samples before: its first 3 readings are q(0)
    assert not np.array_equal(a.tau, b.tau)
    np.testing.assert_array_equal(a.tau[0], b.tau[0])


def test_interrupt_stops_between_chunks_and_keeps_the_series(monkeypatch):
    from robotfb.sim import driver

    real = driver.run_chunk
    calls = []

    def chunk(*args):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(*args)

    monkeypatch.setattr(driver, "run_chunk", chunk)
    monkeypatch.setattr(driver, "chunk_rows", lambda rate, left: min(left, 500))
    r = simulate({"simulation": {"duration": 5.0}})
    assert not r.completed
    assert r.stop_cause.startswith("interrupted at t = ")
    assert r.t.size == 1000 and r.stop_time == pytest.approx(0.999)


def test_batch_equals_single_runs_in_order():
    from robotfb.sim.batch import simulate_batch

    cfgs = [{"gains": {"Kc": kc}, "simulation": {"duration": 1.0}} for kc in (6.0, 10.0)]
    cfgs.append({"observer": {"name": "kalman"}, "sensing": {"noise_std": 1e-4, "seed": 9},
                 "simulation": {"duration": 1.0}})  # fmt: skip
    cfgs.append({"robot": URDF, "trajectory": {"name": "paper"},
                 "simulation": {"duration": 0.3, "engine": "reference"}})  # fmt: skip
    out = simulate_batch(cfgs, workers=2)
    engines = [r.settings["engine"] for r in out]
    assert engines == ["fast (compiled)"] * 3 + ["reference (Python loop)"]
    for cfg, r in zip(cfgs, out, strict=True):
        single = simulate(cfg)
        np.testing.assert_array_equal(r.e, single.e)
        np.testing.assert_array_equal(r.tau, single.tau)


def test_batch_grid_key_is_exact():
    from robotfb.sim.batch import grid_key

    a = build(RunConfig.model_validate({"trajectory": {"name": "paper", "phase": [0.0, 0.0]}}))
    b = build(RunConfig.model_validate({"trajectory": {"name": "paper", "phase": [1e-7, 0.0]}}))
    c = build(RunConfig.model_validate({"trajectory": {"name": "paper", "phase": [0.0, 0.0]},
                                        "gains": {"Kc": 3.0}}))  # fmt: skip
    assert grid_key(a) != grid_key(b)
    assert grid_key(a) == grid_key(c)


def test_batch_rejects_invalid_before_running():
    from robotfb.sim.batch import simulate_batch

    with pytest.raises(ConfigError, match=r"\[gains -> Kc\] must be > 0"):
        simulate_batch([{"simulation": {"duration": 1.0}}, {"gains": {"Kc": -1}}])
