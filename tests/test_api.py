"""The library API takes a run the same way everywhere: dict, RunConfig, TOML path or None."""

import numpy as np
import pytest

import robotfb
from robotfb import RunConfig, check_gains, compare, simulate
from robotfb.config import parse_config
from robotfb.sim.build import build


def test_simulate_takes_a_path_a_dict_and_a_runconfig(tmp_path):
    f = tmp_path / "run.toml"
    f.write_text("[simulation]\nduration = 0.3\n[gains]\nKo1 = 45\n")
    data = {"simulation": {"duration": 0.3}, "gains": {"Ko1": 45}}
    a, b, c = simulate(f), simulate(data), simulate(parse_config(data))
    np.testing.assert_array_equal(a.e, b.e)
    np.testing.assert_array_equal(a.e, c.e)
    with pytest.raises(TypeError, match="a dict, a RunConfig, a TOML path or None"):
        simulate(3)


def test_check_gains_takes_what_simulate_takes(tmp_path):
    kw = {"samples": 20, "seed": 1, "effort": 0.01}  # a small certification budget: fast

    def same(d):
        return {k: v for k, v in d.items() if k != "seconds"}

    ref = check_gains(build(RunConfig()), **kw)
    for run in (RunConfig(), {}):
        res = check_gains(run, **kw)
        assert res.holds == ref.holds and same(res.as_dict()) == same(ref.as_dict())


def test_compare_takes_what_simulate_takes(tmp_path):
    f = tmp_path / "run.toml"
    f.write_text("[simulation]\nduration = 0.2\n")
    a = compare(f, ["kalman"])
    b = compare({"simulation": {"duration": 0.2}}, ["kalman"])
    assert [r.name for r in a] == ["model-free", "kalman"]
    assert a[1].runs[0]["final_abs_e"] == b[1].runs[0]["final_abs_e"]
    assert "check_gains" in robotfb.__all__ and "compare" in robotfb.__all__


def test_compare_as_a_dataframe_with_short_reprs():
    pd = pytest.importorskip("pandas")
    c = compare({"simulation": {"duration": 0.4}}, ["kalman"])
    df = c.to_pandas()
    assert isinstance(df, pd.DataFrame) and list(df.index) == ["model-free", "kalman"]
    for row in c:
        m = row.runs[0]
        assert df.loc[row.name, "rms_abs_e_tail"] == m["rms_abs_e_tail"]
        assert df.loc[row.name, "tail_window"] == m["tail_window"] == 0.2  # half of 0.4 s
        assert df.loc[row.name, "stopped"] == 0
    text = repr(c)
    assert len(text) < 300 and "kalman" in text and "array" not in text
