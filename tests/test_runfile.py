"""Saved runs carry their configuration, settings, units and status, and load back."""

import numpy as np
import pytest

from robotfb import simulate
from robotfb.config import parse_config
from robotfb.sim.build import build
from robotfb.sim.result import SERIES, SimResult
from robotfb.sim.simulate import run as run_setup


@pytest.fixture(scope="module")
def res():
    return simulate({"simulation": {"duration": 0.5}, "gains": {"Ko1": 45.0}})


def test_npz_round_trip_is_exact(res, tmp_path):
    back = SimResult.load(res.save(tmp_path / "r.npz"))
    for k in SERIES:
        np.testing.assert_array_equal(getattr(back, k), getattr(res, k))
    assert back.settings["gains"]["Ko1"] == [45.0, 45.0]
    assert back.config["gains"]["Ko1"] == 45.0
    assert back.completed and back.wall_time == pytest.approx(res.wall_time)
    with np.load(tmp_path / "r.npz") as z:
        assert "units_json" in z.files and "rad/s" in str(z["units_json"])


def test_csv_round_trip_and_header(res, tmp_path):
    p = res.save(tmp_path / "r.csv")
    lines = p.read_text().splitlines()
    assert lines[0].startswith("t,q1,q2,dq1")  # the header row first
    assert any(x.startswith("# settings: {") for x in lines)
    assert any(x.startswith("# units: {") for x in lines)
    assert "# [gains]" in lines
    table = np.loadtxt(p, delimiter=",", skiprows=1)  # the metadata are comments
    assert table.shape == (501, 17)
    back = SimResult.load(p)
    np.testing.assert_allclose(back.q, res.q, rtol=1e-9, atol=1e-12)
    assert back.config["gains"]["Ko1"] == 45.0


def test_saved_configuration_rebuilds_the_run(res, tmp_path):
    back = SimResult.load(res.save(tmp_path / "r.npz"))
    again = run_setup(build(parse_config(back.config)))
    np.testing.assert_array_equal(again.e, res.e)


def test_not_a_run(tmp_path):
    bad = tmp_path / "x.csv"
    bad.write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match="not a saved run"):
        SimResult.load(bad)
