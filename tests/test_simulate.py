"""The sampled closed loop: the paper scenario converges, the discretisation converges as dt
shrinks, it agrees with a fine-step solution of the continuous closed loop, and stop rules work."""

import numpy as np
import pytest

from robotfb import simulate
from robotfb.config import RunConfig
from robotfb.sim.build import build
from robotfb.sim.reference import simulate_continuous


def test_paper_scenario_converges(paper_run):
    r = paper_run
    assert r.completed
    assert r.t[-1] == pytest.approx(60.0)
    assert np.linalg.norm(r.e[-1]) < 1e-4  # m
    assert np.linalg.norm(r.q[-1] - r.qh[-1]) < 1e-4  # rad
    # Fig. 1 scale: e1(0) is about -0.47 m with the documented xd(0)
    assert r.e[0, 0] == pytest.approx(-0.4707, abs=1e-4)
    # Fig. 3: qt starts at q(0) - qh(0) = 0.4 rad
    np.testing.assert_allclose(r.q[0] - r.qh[0], [0.4, 0.4])


def test_paper_scenario_metrics(paper_run):
    m = paper_run.metrics()
    assert m["final_abs_e"] < 1e-4
    assert m["rms_abs_e_tail"] < 1e-4
    assert m["max_abs_e"] == pytest.approx(np.linalg.norm(paper_run.e, axis=1).max())
    assert m["samples"] == 60001


def run_e(dt, duration):
    r = simulate({"simulation": {"dt": dt, "duration": duration}})
    return r.t, r.e


def test_converges_as_dt_shrinks():
    """e(t) differences between dt, dt/2, dt/4 over the transient shrink at first order."""
    T = 5.0
    _, e1 = run_e(1e-3, T)
    _, e2 = run_e(5e-4, T)
    _, e4 = run_e(2.5e-4, T)
    d12 = np.abs(e1 - e2[::2]).max()
    d24 = np.abs(e2 - e4[::2]).max()
    assert d12 < 2e-3  # stated tolerance for halving the default step, m
    assert 1.6 < d12 / d24 < 2.6  # first-order convergence (ratio 2)


def test_agrees_with_continuous_closed_loop():
    """Sampled loop at the default dt vs RK4 of the continuous loop with h = 0.2 ms (10 s)."""
    T, h = 10.0, 2e-4
    setup = build(RunConfig.model_validate({"simulation": {"duration": T}}))
    t_ref, e_ref, _ = simulate_continuous(setup, h, T)
    r = simulate(setup.config)
    idx = np.round(r.t / h).astype(int)
    np.testing.assert_allclose(t_ref[idx], r.t, atol=1e-9)
    diff = np.linalg.norm(r.e - e_ref[idx], axis=1)
    assert diff.max() < 5e-3  # m, the requirement (measured: 1.7e-3)
    assert diff[-1] < 1e-4


def test_singular_start_is_refused():
    from robotfb.errors import ConfigError

    with pytest.raises(ConfigError, match=r"\[initial -> q0\] \[0.4, 0.0\] is singular"):
        simulate({"initial": {"q0": [0.4, 0.0]}})


def test_unstable_sampling_stops_beyond_bound():
    r = simulate({"gains": {"Ko1": 1000}, "simulation": {"dt": 0.01, "duration": 5}})
    assert not r.completed
    assert r.stop_time == pytest.approx(0.03)
    assert "beyond bound" in r.stop_cause
    assert r.t.size == 3  # the partial series is kept
    m = r.metrics()
    assert m["completed"] is False and m["stop_time"] == pytest.approx(0.03)


def test_singular_on_the_way():
    """A path that leaves the reach stretches the arm to a singularity: stopped, not crashed."""
    r = simulate(
        {
            "observer": {"name": "kalman"},
            "trajectory": {"name": "paper", "center": [0.0, 1.05]},
            "simulation": {"duration": 20},
        }
    )
    assert not r.completed
    assert "Jacobian near singular" in r.stop_cause
    assert r.stop_time == pytest.approx(1.868)
    # with the model-free observer the outcome near the singularity depends on rounding (the
    # boundary-layer effect): the two engines, the same arithmetic, take the same one
    cfg = {"trajectory": {"name": "paper", "center": [0.0, 1.05]}, "simulation": {"duration": 20}}
    r2 = simulate(cfg)
    cfg["simulation"]["engine"] = "reference"
    r3 = simulate(cfg)
    assert (r2.completed, r2.stop_time, r2.stop_cause) == (
        r3.completed,
        r3.stop_time,
        r3.stop_cause,
    )
    np.testing.assert_array_equal(r2.e, r3.e)


def test_record_every_decimates():
    full = simulate({"simulation": {"duration": 1.0}})
    dec = simulate({"simulation": {"duration": 1.0, "record_every": 10}})
    assert dec.t.size == 101
    np.testing.assert_allclose(dec.e, full.e[::10])


def test_substeps_change_little():
    a = simulate({"simulation": {"duration": 2.0}})
    b = simulate({"simulation": {"duration": 2.0, "substeps": 4}})
    # Before qt reaches the Sgn boundary layer (t < 0.5 s) the plant's RK4 error is at the
    # 1e-11 m level and shrinks by 2^4 per halving; after it, a 1e-11 perturbation can move the
    # sample at which qt enters the layer, measured 1.1e-5 m: still far below the ~1e-3 m
    # effect of halving dt (test_converges_as_dt_shrinks).
    early = a.t < 0.5
    assert np.abs(a.e[early] - b.e[early]).max() < 1e-10
    assert np.abs(a.e - b.e).max() < 1e-4


def test_progress_callback(monkeypatch):
    from robotfb.sim import driver

    monkeypatch.setattr(driver, "chunk_rows", lambda rate, left: min(left, 50))
    for eng in ("reference", "auto"):
        seen = []
        simulate({"simulation": {"duration": 0.5, "engine": eng}}, progress=seen.append)
        assert seen[0] == 0.0 and seen[-1] == 1.0 and len(seen) > 10  # once per chunk
        assert seen == sorted(seen)


def test_settings_record_the_reconstructions(paper_run):
    s = paper_run.settings
    assert s["gains"]["Ko2"] == [39.0, 39.0]
    assert s["gains"]["Ko2 source"].startswith("derived")
    assert s["initial"]["qh0 [rad] (not in the paper)"] == [0.0, 0.0]
    assert s["robot parameters"]["l2 [m] (not in the paper; project default 0.6)"] == 0.6
