"""The sampled-loop stability check (robotfb.theorem.floquet, robotfb stability): verdicts
against the simulation itself (a second method: does the run converge or diverge), the
periods of the trajectories, and the command's output and exit codes."""

from __future__ import annotations

import json
import math

import pytest
from typer.testing import CliRunner

from robotfb.cli import app
from robotfb.config import load_config, parse_config
from robotfb.sim.build import as_setup, build
from robotfb.sim.simulate import simulate
from robotfb.theorem import floquet

runner = CliRunner()
SHORT = {"simulation": {"dt": 0.02, "duration": 30.0}}


def test_period_of_the_trajectories():
    paper = as_setup(None).blocks.trajectory
    assert floquet.period_of(paper) == pytest.approx(20 * math.pi, rel=1e-12)
    circle = as_setup({"trajectory": {"name": "circle", "period": 4.0}}).blocks.trajectory
    assert floquet.period_of(circle) == pytest.approx(4.0, rel=1e-12)
    liss = as_setup({"trajectory": {"name": "lissajous", "period": [10.0, 5.0]}}).blocks
    assert floquet.period_of(liss.trajectory) == pytest.approx(10.0, rel=1e-12)


def test_paper_stable_at_20ms_and_its_multiplier_is_the_task_error_decay():
    res = floquet.check(as_setup(SHORT))
    assert res.stable and res.stopped is None and not res.periodic
    assert res.samples == round(20 * math.pi / 0.02)
    # the slowest mode decays like e^(-alpha t) (alpha = 1): log10 rho ~ -T / ln 10 = -27.3
    assert res.log10_rho == pytest.approx(-20 * math.pi / math.log(10), rel=0.05)


def test_unstable_where_the_simulation_diverges():
    for data in (
        {"simulation": {"dt": 0.04, "duration": 30.0}},
        {**load_config("examples/theorem_gains.toml").model_dump(exclude_unset=True)},
    ):
        cfg = parse_config(data)
        res = floquet.check(build(cfg))
        assert not res.stable and res.log10_rho > 0
        assert not simulate(cfg).completed  # the run itself diverges


def test_max_dt_brackets_the_simulation_boundary():
    cfg = parse_config(SHORT)
    m = floquet.max_dt(cfg, rel=0.05)
    lo, hi = m["dt_stable"], m["dt_unstable"]
    assert lo < hi <= lo * 1.05 and 0.02 <= lo
    assert simulate(floquet.with_dt(cfg, lo)).completed
    assert not simulate(floquet.with_dt(cfg, hi)).completed


def test_cli_verdicts_and_exit_codes():
    args = ["stability", "--duration", "30", "--no-max-dt", "--no-roa"]
    ok = runner.invoke(app, [*args, "--dt", "0.02"])
    assert ok.exit_code == 0, ok.output
    assert "verdict: STABLE: spectral radius" in ok.output
    assert "not an integer" in ok.output  # the paper's period is not a whole number of samples
    bad = runner.invoke(app, [*args, "--dt", "0.04", "--json"])
    assert bad.exit_code == 1
    d = json.loads(bad.output)["stability"]
    assert d["verdict"] == "UNSTABLE" and d["stopped"].startswith("stopped at t = ")


def test_cli_bad_input_is_one_line():
    res = runner.invoke(app, ["stability", "--delay", "3", "--no-roa", "--no-max-dt"])
    assert res.exit_code == 2
    assert "[sensing -> delay]" in res.output and "Traceback" not in res.output


def test_a_whole_number_of_samples_per_period_gives_floquet_multipliers():
    """A circle of period 2 s at dt = 2 ms: 1000 samples per period, the sampled loop is
    periodic and the window's transition matrix is the monodromy matrix (the zoh observer:
    the step map is smooth)."""
    cfg = {"trajectory": {"name": "circle", "period": 2.0},
           "observer": {"name": "model-free", "discretization": "zoh"},
           "simulation": {"dt": 0.002, "duration": 4.0}}  # fmt: skip
    res = floquet.check(as_setup(cfg), settle=16.0)
    assert res.periodic and res.samples == 1000 and "Floquet multipliers" in res.note
    assert res.window == pytest.approx((16.0, 18.0))
    assert res.stable and res.log10_rho < -0.5


def test_closure_tells_a_run_off_a_periodic_orbit():
    """The implicit Sgn on that circle: qt switches sign every period (no sliding); the run is
    bounded, its window does not close (the closure says so) and perturbations grow along it
    (benchmarks/stability.py: the simulation completes with |e| <= 5.6e-4 m)."""
    cfg = {"trajectory": {"name": "circle", "period": 2.0},
           "simulation": {"dt": 0.002, "duration": 4.0}}  # fmt: skip
    res = floquet.check(as_setup(cfg), settle=16.0)
    assert res.closure > 1e-3 and not res.stable and res.stopped is None
