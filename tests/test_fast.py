"""The compiled fast path against the reference numpy loop.

Both run the same algorithm on the same inputs (the trajectory on the sample grid, the same
seeded noise), so they agree to rounding: 1e-9 relative to each series' scale, for every
built-in observer, sensing, saturation, integrator and decimation setting. One exception is
stated and tested separately: with the default `implicit` model-free observer the discrete loop
amplifies 1-ulp differences once qt first enters the Sgn boundary layer (|qt| ~ Ko3 dt^2, at
t ~ 0.7 s in the paper scenario) to a bounded 2e-5 m in e and 0.5 N m in tau at single samples;
before that the paths agree to 1e-9, and every metric of the 60 s run agrees to 1e-5 relative.
"""

import json
import math

import numpy as np
import pytest

from robotfb import simulate
from robotfb.config import RunConfig
from robotfb.sim import fast
from robotfb.sim.build import build

URDF = {  # examples/planar2.urdf as the paper's robot
    "name": "urdf",
    "path": "examples/planar2.urdf",
    "q0": [0.4, 0.4],
    "task": "planar",
    "axes": "xz",
    "gravity": [0, 0, -9.8],
}
SERIES = ("t", "q", "dq", "qh", "dqh", "x", "xd", "e", "tau")
NOISY = {"counts_per_rev": 4096, "noise_std": 2e-4, "delay": 2, "seed": 3}
CASES = [
    {"observer": {"name": "model-free", "discretization": "euler"}},
    {"observer": {"name": "model-free", "discretization": "zoh"}},
    {"observer": {"name": "high-gain"}},
    {"observer": {"name": "high-gain", "model_based": True}},
    {"observer": {"name": "dirty-derivative"}},
    {"observer": {"name": "levant"}},
    {"observer": {"name": "kalman"}},
    {"observer": {"name": "kalman", "model": "cv"}},
    {"observer": {"name": "exact"}},
    {"observer": {"name": "kalman"}, "sensing": NOISY},
    {"observer": {"name": "dirty-derivative"}, "sensing": NOISY},
    {"observer": {"name": "levant"}, "sensing": NOISY},
    {"observer": {"name": "high-gain"}, "actuation": {"torque_limit": [40.0, 15.0]}},
    {
        "observer": {"name": "exact"},
        "simulation": {"integrator": "euler", "substeps": 3, "record_every": 7},
    },
    {
        "observer": {"name": "kalman"},
        "initial": {"observer_init": "at-rest"},
        "model": {"p4": 24.0},
    },
]


def both(cfg, duration):
    cfg = json.loads(json.dumps(cfg))
    cfg.setdefault("simulation", {})["duration"] = duration
    a = simulate(cfg)
    cfg["simulation"]["engine"] = "reference"
    b = simulate(cfg)
    assert a.settings["engine"] == "fast (compiled)"
    assert b.settings["engine"] == "reference (numpy)"
    return a, b


def assert_agree(a, b, upto=None):
    assert a.t.size == b.t.size
    keep = slice(None) if upto is None else a.t < upto
    for k in SERIES:
        x, y = getattr(a, k)[keep], getattr(b, k)[keep]
        scale = max(1.0, float(np.abs(y).max()))
        assert np.abs(x - y).max() <= 1e-9 * scale, (k, np.abs(x - y).max())


@pytest.mark.parametrize("cfg", CASES, ids=lambda c: json.dumps(c)[:60])
def test_fast_equals_reference(cfg):
    a, b = both(cfg, 4.0)
    assert a.completed and b.completed
    assert_agree(a, b)


def test_implicit_model_free_agrees_until_the_boundary_layer_then_in_metrics(paper_run):
    ref = simulate({"simulation": {"engine": "reference"}})
    assert paper_run.settings["engine"] == "fast (compiled)"
    assert_agree(paper_run, ref, upto=0.65)
    ma, mb = paper_run.metrics(), ref.metrics()
    for k in (
        "max_abs_e",
        "final_abs_e",
        "rms_abs_e_tail",
        "max_abs_qt",
        "final_abs_qt",
        "rms_velocity_error",
        "max_abs_tau",
        "rms_tau",
    ):
        assert ma[k] == pytest.approx(mb[k], rel=1e-5), k
    assert np.abs(paper_run.e - ref.e).max() < 5e-5  # the bounded sample-timing effect


def test_stop_rules_agree():
    for cfg in (
        {"gains": {"Ko1": 1000}, "simulation": {"dt": 0.01, "duration": 5}},
        {"observer": {"name": "kalman"}, "trajectory": {"name": "paper", "center": [0.0, 1.05]}},
        {"observer": {"name": "kalman"}, "trajectory": {"name": "paper", "center": [0.0, 1.3]}},
    ):
        a, b = both(cfg, 20.0 if "trajectory" in cfg else 5.0)
        assert not a.completed and not b.completed
        assert a.stop_time == pytest.approx(b.stop_time)
        assert a.stop_cause.split(":")[0] == b.stop_cause.split(":")[0]
        assert a.t.size == b.t.size


def test_unsupported_runs_fall_back_or_refuse():
    from robotfb.errors import ConfigError
    from robotfb.observers.kalman import KalmanObserver
    from robotfb.robots.planar2 import Planar2
    from robotfb.sim.simulate import run

    s = build(RunConfig())
    assert fast.unsupported(s) is None

    class NotPlanar2(Planar2):
        pass

    object.__setattr__(s, "plant", NotPlanar2())
    assert "planar2 and URDF robots (robot: 'planar2' is not a URDF robot)" in fast.unsupported(s)

    class PluginObserver(KalmanObserver):  # defined outside robotfb.observers: a plugin
        pass

    s = build(RunConfig.model_validate({"simulation": {"engine": "fast", "duration": 0.1}}))
    object.__setattr__(s, "observer", PluginObserver(2, 1e-3, s.gains))
    assert "is a plugin (no compiled kernel)" in fast.unsupported(s)
    with pytest.raises(ConfigError, match=r"\[simulation -> engine\] \"fast\" is not available"):
        run(s)
    # engine = "auto" takes the reference loop for it
    object.__setattr__(s, "config", RunConfig.model_validate({"simulation": {"duration": 0.1}}))
    assert run(s).settings["engine"] == "reference (numpy)"


def test_noise_draws_match_the_sensor():
    s = build(RunConfig.model_validate({"sensing": {"noise_std": 1e-3, "seed": 5}}))
    draws = fast.noise_draws(s, 50)
    sensor = s.sensor.fresh()
    q = np.zeros(2)
    for k in range(50):
        np.testing.assert_array_equal(sensor.read(q), draws[k])


def test_batch_equals_single_runs_in_order():
    from robotfb.sim.batch import simulate_batch

    cfgs = [{"gains": {"Kc": kc}, "simulation": {"duration": 1.0}} for kc in (6.0, 10.0, 14.0)]
    cfgs.append(
        {
            "observer": {"name": "kalman"},
            "sensing": {"noise_std": 1e-4, "seed": 9},
            "simulation": {"duration": 1.0},
        }
    )
    cfgs.append(
        {
            "robot": URDF,
            "trajectory": {"name": "paper"},
            "simulation": {"duration": 0.3, "engine": "reference"},
        }
    )
    out = simulate_batch(cfgs, workers=2)
    assert [r.settings["engine"] for r in out] == ["fast (compiled)"] * 4 + ["reference (numpy)"]
    for cfg, r in zip(cfgs, out, strict=True):
        single = simulate(cfg)
        np.testing.assert_array_equal(r.e, single.e)
        np.testing.assert_array_equal(r.tau, single.tau)


def test_batch_rejects_invalid_before_running():
    from robotfb.errors import ConfigError
    from robotfb.sim.batch import simulate_batch

    with pytest.raises(ConfigError, match=r"\[gains -> Kc\] must be > 0"):
        simulate_batch([{"simulation": {"duration": 1.0}}, {"gains": {"Kc": -1}}])


def test_batch_runs_reference_configs_on_worker_processes():
    from robotfb.sim.batch import simulate_batch

    cfgs = [
        {
            "robot": URDF,
            "trajectory": {"name": "paper"},
            "gains": {"Kc": kc},
            "simulation": {"duration": 0.3, "engine": "reference"},
        }
        for kc in (8.0, 12.0, 16.0)
    ]
    out = simulate_batch(cfgs, workers=2)
    for cfg, r in zip(cfgs, out, strict=True):
        np.testing.assert_array_equal(r.tau, simulate(cfg).tau)
    assert not np.array_equal(out[0].tau, out[1].tau)


def test_rk4_stage_rotation_equals_libm():
    """The planar2 RK4 stages rotate the sample's sin/cos by their offsets: within 2.5e-16 of
    libm at ``a + d`` for the polynomial range |d| <= 0.01, and libm itself beyond it."""
    rng = np.random.default_rng(3)
    worst = 0.0
    for _ in range(2000):
        a = rng.uniform(-10, 10)
        for d in (rng.uniform(-0.01, 0.01), rng.uniform(-1e-6, 1e-6), 0.0, 0.01, -0.01):
            d = (a + d) - a  # an offset with a + d exact, so libm's argument is the true angle
            c, s = fast._rotate(a, math.cos(a), math.sin(a), d)
            worst = max(worst, abs(c - math.cos(a + d)), abs(s - math.sin(a + d)))
    assert worst < 2.5e-16
    a, d = 0.7, 0.3
    assert fast._rotate(a, math.cos(a), math.sin(a), d) == (math.cos(a + d), math.sin(a + d))
