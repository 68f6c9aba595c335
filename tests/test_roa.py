"""robotfb roa: classification, the empirical radius, initial offsets, the dt boundary."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from robotfb.cli import app
from robotfb.config import parse_config
from robotfb.explore import roa, theorem
from robotfb.explore.roa import initial_z
from robotfb.explore.spec import Base
from robotfb.sim.build import build
from robotfb.sim.result import SimResult

cli = CliRunner()


def fake(e_tail, qt_tail=0.0, completed=True):
    t = np.linspace(0.0, 10.0, 101)
    e = np.zeros((101, 2))
    e[:80, 0] = 1.0  # large before the tail
    e[80:, 0] = e_tail
    q = np.zeros((101, 2))
    q[80:, 1] = qt_tail
    z = np.zeros((101, 2))
    return SimResult(t, q, z, z, z, z, z, e, z, completed=completed)


def test_classify():
    assert roa.classify(fake(1e-4), 1e-3, 0.2) == "converged"
    assert roa.classify(fake(1e-2), 1e-3, 0.2) == "bounded"
    assert roa.classify(fake(1e-4, qt_tail=5e-3), 1e-3, 0.2) == "bounded"
    assert roa.classify(fake(1e-4, completed=False), 1e-3, 0.2) == "stopped"
    assert roa.classify(fake(1e-4), 1e-3, 0.5) == "bounded"  # the tail reaches the transient


def test_empirical_radius():
    reg = roa.Region([("qh0", 1.0)], np.zeros((5, 2)), np.array([3.0, 1.0, 5.0, 2.0, 4.0]),
                     ["converged", "converged", "stopped", "converged", "converged"], [""] * 5,
                     1.0, 1e-3, 0.2)  # fmt: skip
    assert reg.radius() == (4.0, 5.0)
    reg.status[0] = "bounded"
    assert reg.radius() == (2.0, 3.0)
    reg.status = ["converged"] * 5
    assert reg.radius() == (5.0, None)


def test_offsets_set_the_initial_errors():
    base = Base.of({"initial": {"observer_init": "at-rest"}})
    setup0 = build(parse_config(base.data))
    z0, _ = initial_z(setup0)
    d = roa.start_config(base, {"qh0": np.array([0.1, -0.2]), "dqh0": np.array([1.0, 2.0])})
    s = build(parse_config(d))
    z, _ = initial_z(s)
    n = 2
    # qt(0) = q(0) - qh(0): at rest qh(0) = q(0), so qt(0) = -offset
    assert z[2 * n : 3 * n] == pytest.approx([-0.1, 0.2], abs=1e-15)
    # (24): qh'(0) = y(0) + Ko1 qt(0) + Kc q(0), so s(0) = q'(0) - qh'(0) + alpha qt(0) (36)
    # moves by -(dy + Ko1 dqt) + alpha dqt
    dqt = np.array([-0.1, 0.2])
    expected = z0[3 * n :] - (np.array([1.0, 2.0]) + 40 * dqt) + 1.0 * dqt
    assert z[3 * n :] == pytest.approx(expected, abs=1e-12)
    # only q0: the at-rest observer starts at rest at the new q(0)
    d = roa.start_config(base, {"q0": np.array([0.05, 0.0])})
    assert d["initial"] == {"observer_init": "at-rest", "q0": [0.45, 0.4]}


def test_cli_roa_planar2(tmp_path):
    png = tmp_path / "roa.png"
    r = cli.invoke(app, ["roa", "--duration", "8", "--samples", "24", "--theorem-samples", "100",
                         "--theorem-effort", "0.1", "--tol", "0.01", "--json",
                         "--plot", str(png)])  # fmt: skip
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    c = d["counts"]
    assert sum(c.values()) == 24 and c["converged"] > 0 and c["stopped"] > 0
    pts = d["points"]
    r_ok, r_fail = d["empirical_radius"], d["first_not_converged_z0_norm"]
    assert all(p["status"] == "converged" for p in pts if p["z0_norm"] <= r_ok)
    assert any(p["z0_norm"] == r_fail and p["status"] != "converged" for p in pts)
    setup = build(parse_config({"simulation": {"duration": 8.0}}))
    assert d["theorem_radius"] == theorem.theorem(setup, samples=100, effort=0.1).radius > 0
    assert d["base_z0_norm"] == pytest.approx(np.linalg.norm(initial_z(setup)[0]))
    dt = d["dt_boundary"]
    assert dt["dt_fails"] / dt["dt_converges"] <= 1.02
    assert dt["Ko1_dt"] == pytest.approx(40 * dt["dt_converges"])
    assert png.stat().st_size > 5000


def test_dt_limit_brackets_the_boundary():
    data = {"simulation": {"duration": 5.0}, "initial": {"observer_init": "at-rest"}}
    dt = roa.dt_limit(Base.of(data), tol=1e-2, rel=0.05)
    assert dt["dt_converges"] is not None and dt["dt_fails"] is not None
    assert dt["dt_fails"] / dt["dt_converges"] <= 1.05
    runs = roa._run(
        [{**data, "simulation": {"duration": 5.0, "dt": dt["dt_converges"]}},
         {**data, "simulation": {"duration": 5.0, "dt": dt["dt_fails"]}}], 1e-2, 0.2,
    )  # fmt: skip
    assert runs[0][0] == "converged" and runs[1][0] != "converged"
    assert dt["fails_as"][0] == runs[1][0]


def test_cli_roa_stock_arm_and_errors():
    r = cli.invoke(app, ["roa", "--robot", "ur5", "--duration", "1", "--samples", "6",
                         "--vary-initial", "q0=0.05", "--theorem-samples", "0",
                         "--no-dt-boundary"])  # fmt: skip
    assert r.exit_code == 0, r.output
    assert "6 initial errors (q0 +- 0.05 rad" in r.stdout and "empirical radius" in r.stdout
    for args, msg in [
        (["--vary-initial", "y0"], "KEY must be one of q0, qh0, dqh0"),
        (["--vary-initial", "qh0=-1"], "WIDTH must be > 0"),
        (["--tail", "2"], "--tail must be in (0, 1]"),
    ]:
        r = cli.invoke(app, ["roa", *args])
        assert r.exit_code == 2 and msg in r.output, (args, r.output)


def test_dqh0_needs_the_model_free_observer():
    with pytest.raises(Exception, match="model-free observer"):
        roa.region({"observer": {"name": "kalman"}}, ["dqh0"], samples=2)


def test_each_sample_is_built_once_and_run_from_that_build(monkeypatch):
    import robotfb.sim.batch as batch
    import robotfb.sim.build as sim_build

    calls = []
    real = sim_build.build
    monkeypatch.setattr(sim_build, "build", lambda *a, **k: calls.append(1) or real(*a, **k))
    monkeypatch.setattr(batch, "build", lambda *a, **k: pytest.fail("built again to run"))
    base = {"simulation": {"duration": 0.5}}
    reg = roa.region(base, ["qh0=0.01"], samples=5, theorem_samples=0, dt_boundary=False)
    assert len(calls) == 1 + 5  # the base, then each sample once
    assert len(reg.status) == 5 and np.all(np.isfinite(reg.z0))
