"""Controllers as a comparison axis and in the other commands (cli/compare.py,
analysis/compare.py, compare_format.py, check-gains, sweep): through Typer's CliRunner,
asserting on what is printed and written."""

from __future__ import annotations

import csv
import io
import json

from typer.testing import CliRunner

from robotfb.analysis.compare_format import two_way
from robotfb.cli import app

RUN = ["--duration", "0.3"]


def invoke(*args: str):
    return CliRunner().invoke(app, list(args))


def test_two_controllers_two_observers_give_a_two_way_table():
    r = invoke("compare", "--controller", "pd-gravity", "--observer", "exact", *RUN)
    assert r.exit_code == 0, r.output
    lines = r.output.splitlines()
    names = [" ".join(ln.split()[0:3]) for ln in lines if ln.split()[1:2] == ["/"]]
    # the paper's pair first, then controllers x observers in order
    assert names == ["paper / model-free", "paper / exact", "pd-gravity / model-free",
                     "pd-gravity / exact"]  # fmt: skip
    assert "controllers x observers" in r.output
    grid = r.output[r.output.index("controllers x observers") :].splitlines()
    assert grid[1].split() == ["controller", "model-free", "exact"]
    assert grid[3].split()[0] == "paper" and grid[4].split()[0] == "pd-gravity"


def test_controllers_alone_use_the_scenario_observer_and_csv_has_a_controller_column():
    r = invoke("compare", "--controller", "computed-torque", "--format", "csv", *RUN)
    assert r.exit_code == 0, r.output
    rows = list(csv.DictReader(io.StringIO(r.output)))
    assert [(x["controller"], x["observer"]) for x in rows] == [
        ("paper", "model-free"),
        ("computed-torque", "model-free"),
    ]
    assert all(float(x["max_abs_tau"]) > 0 for x in rows)


def test_compare_json_keys_rows_by_controller_and_observer():
    r = invoke("compare", "--controller", "slotine-li", "--json", *RUN)
    assert r.exit_code == 0, r.output
    out = json.loads(r.output)
    assert set(out["runs"]) == {"paper / model-free", "slotine-li / model-free"}
    assert [o["controller"] for o in out["observers"]] == ["paper", "slotine-li"]


def test_compare_without_controllers_is_unchanged():
    r = invoke("compare", "--observer", "exact", "--format", "csv", *RUN)
    assert r.exit_code == 0, r.output
    head = r.output.splitlines()[0].split(",")
    assert head[0] == "observer" and "controller" not in head


def test_unknown_controller_and_bad_controller_option_exit_2():
    r = invoke("compare", "--controller", "pd-gravty", *RUN)
    assert r.exit_code == 2 and "did you mean 'pd-gravity'" in r.output
    assert "Traceback" not in r.output
    r = invoke(
        "compare", "--controller", "pd-gravity", "--set", "controllers.pd-gravity.omega=-1", *RUN
    )
    assert r.exit_code == 2 and "controllers -> pd-gravity" in r.output


def test_two_way_needs_two_of_each():
    s = {"observer": "a", "controller": "paper", "rms_abs_e_rest": 1.0, "error": None,
         "diverged": [], "seeds": 1, "rms_abs_e_transient": 1.0}  # fmt: skip
    assert two_way([s, {**s, "controller": "x"}]) == ""
    assert "controllers x observers" in two_way(
        [
            s,
            {**s, "observer": "b"},
            {**s, "controller": "x"},
            {**s, "controller": "x", "observer": "b"},
        ]
    )


def test_check_gains_is_not_applicable_for_another_controller():
    r = invoke("check-gains", "--set", "controller.name=pd-gravity", "--effort", "0.02")
    assert r.exit_code == 3, r.output
    line = [ln for ln in r.output.splitlines() if ln.startswith("verdict:")]
    assert len(line) == 1 and "NOT APPLICABLE" in line[0] and "'pd-gravity'" in line[0]


def test_sweep_over_controller_name(tmp_path):
    out = tmp_path / "s.csv"
    r = invoke("sweep", "--vary", "controller.name=paper,computed-torque", "--duration", "0.2",
               "--jobs", "1", "--out", str(out))  # fmt: skip
    assert r.exit_code == 0, r.output
    rows = list(csv.DictReader(out.open()))
    assert [x["controller.name"] for x in rows] == ["paper", "computed-torque"]
    assert rows[0]["max_abs_tau"] != rows[1]["max_abs_tau"]


def test_compare_over_several_observers_runs_one_bound_driver_with_the_same_bits():
    import numpy as np

    from robotfb.analysis.compare import compare
    from robotfb.config import RunConfig
    from robotfb.sim.simulate import simulate

    base = {"simulation": {"duration": 0.3}, "sensing": {"noise_std": 1e-4, "seed": 2}}
    rows = compare(RunConfig.model_validate(base), ["exact"], controllers=["pd-gravity"])
    assert [(r.controller, r.name) for r in rows] == [
        ("paper", "model-free"), ("paper", "exact"),
        ("pd-gravity", "model-free"), ("pd-gravity", "exact"),
    ]  # fmt: skip
    for row in rows:
        assert row.result.settings["fast path driver"].startswith("bound kernels")
        one = simulate({**base, "observer": {"name": row.name},
                        "controller": {"name": row.controller}})  # fmt: skip
        np.testing.assert_array_equal(row.result.tau, one.tau)  # its own inlined driver
        np.testing.assert_array_equal(row.result.dqh, one.dqh)
    alone = compare(RunConfig.model_validate(base), [])  # the baseline only: inlined
    assert "fast path driver" not in alone[0].result.settings
