"""Saved runs carry their configuration, settings, units and status, and load back."""

import json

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


def test_csv_is_plain_with_a_sidecar(res, tmp_path):
    p = res.save(tmp_path / "r.csv")
    lines = p.read_text().splitlines()
    assert lines[0].startswith("t,q1,q2,dq1")  # the header row, then only data rows
    assert not any(x.startswith("#") for x in lines)
    table = np.loadtxt(p, delimiter=",", skiprows=1)
    assert table.shape == (501, 17)
    meta = json.loads((tmp_path / "r.json").read_text())
    assert meta["settings"]["gains"]["Ko1"] == [45.0, 45.0]
    assert meta["columns"]["dq2"] == "rad/s" and meta["units"]["t"] == "s"
    assert "[gains]" in meta["config_toml"]
    back = SimResult.load(p)
    np.testing.assert_allclose(back.q, res.q, rtol=1e-9, atol=1e-12)
    assert back.config["gains"]["Ko1"] == 45.0
    assert back.settings["gains"]["Ko1"] == [45.0, 45.0]


def test_csv_reads_with_default_pandas_and_polars(res, tmp_path):
    pd = pytest.importorskip("pandas")
    pl = pytest.importorskip("polars")
    p = res.save(tmp_path / "r.csv")
    names, table = res.columns()
    a = pd.read_csv(p)
    assert list(a.columns) == names and a.shape == table.shape
    np.testing.assert_allclose(a.to_numpy(), table, rtol=1e-9, atol=1e-12)
    b = pl.read_csv(p)
    assert b.columns == names and b.shape == table.shape
    np.testing.assert_allclose(b.to_numpy(), table, rtol=1e-9, atol=1e-12)


def test_parquet_is_exact_with_metadata_in_the_schema(res, tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    pd = pytest.importorskip("pandas")
    pl = pytest.importorskip("polars")
    p = res.save(tmp_path / "r.parquet")
    meta = json.loads(pq.read_schema(p).metadata[b"robotfb"])
    assert meta["settings"]["gains"]["Ko1"] == [45.0, 45.0] and meta["columns"]["q1"].startswith(
        "rad"
    )
    names, table = res.columns()
    np.testing.assert_array_equal(pd.read_parquet(p)[names].to_numpy(), table)
    np.testing.assert_array_equal(pl.read_parquet(p).to_numpy(), table)
    back = SimResult.load(p)
    for k in SERIES:
        np.testing.assert_array_equal(getattr(back, k), getattr(res, k))
    assert back.config["gains"]["Ko1"] == 45.0


def test_older_csv_with_comment_lines_still_loads(res, tmp_path):
    names, table = res.columns()
    p = tmp_path / "old.csv"
    with open(p, "w") as f:
        f.write(",".join(names) + "\n# [gains]\n# Ko1 = 45.0\n")
        f.write('# settings: {"observer": "model-free"}\n')
        np.savetxt(f, table, delimiter=",", fmt="%.10g")
    back = SimResult.load(p)
    assert back.config == {"gains": {"Ko1": 45.0}}
    assert back.settings == {"observer": "model-free"}
    np.testing.assert_allclose(back.e, res.e, rtol=1e-9, atol=1e-12)


def test_to_pandas_is_time_indexed_with_units(res):
    pytest.importorskip("pandas")
    df = res.to_pandas()
    assert df.index.name == "t" and df.shape == (res.t.size, 16)
    np.testing.assert_array_equal(df.index.to_numpy(), res.t)
    np.testing.assert_array_equal(df["e2"].to_numpy(), res.e[:, 1])
    np.testing.assert_array_equal(df["tau1"].to_numpy(), res.tau[:, 0])
    assert df.attrs["units"]["dqh1"] == "rad/s" and df.attrs["units"]["tau2"].startswith("N m")
    assert df.attrs["settings"]["gains"]["Ko1"] == [45.0, 45.0]


def test_short_repr(res):
    text = repr(res)
    assert len(text) < 200 and "501 samples" in text and "completed" in text


def test_saved_configuration_rebuilds_the_run(res, tmp_path):
    back = SimResult.load(res.save(tmp_path / "r.npz"))
    again = run_setup(build(parse_config(back.config)))
    np.testing.assert_array_equal(again.e, res.e)


def test_not_a_run(tmp_path):
    bad = tmp_path / "x.csv"
    bad.write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match="not a saved run"):
        SimResult.load(bad)
