"""The task runners: a Dask LocalCluster gives the same rows as this process, bit for bit."""

import csv
import json
import math

import pytest
from typer.testing import CliRunner

from robotfb.cli import app
from robotfb.explore import runner, sweep

TIMING = {"wall_time", "real_time_factor"}


def same(a, b):
    return a == b or (isinstance(a, float) and math.isnan(a) and math.isnan(b))


def by_run(rows):
    return {r["run"]: {k: v for k, v in r.items() if k not in TIMING} for r in rows}


def test_local_cluster_equals_local_bit_for_bit(tmp_path):
    distributed = pytest.importorskip("distributed")
    p = sweep.plan(
        {"simulation": {"duration": 1.0}, "sensing": {"noise_std": 1e-4}},
        ["gains.Kc=5:20:3", "simulation.dt=0.001,0.05"],
        seeds=2,
    )
    local = sweep.run(p, tmp_path / "a.csv", jobs=1)
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None
        ) as lc,
        distributed.Client(lc) as client,
    ):
        remote = sweep.run(p, tmp_path / "b.csv", cluster=client)
    a, b = by_run(local.rows), by_run(remote.rows)
    assert sorted(a) == sorted(b) == list(range(12))
    statuses = {r["status"] for r in a.values()}
    assert statuses == {"completed", "stopped"}  # dt = 0.05 diverges
    for i in a:
        assert a[i].keys() == b[i].keys()
        assert all(same(a[i][k], b[i][k]) for k in a[i]), i
    # the noise seeds differ, so the seeds' rows differ
    assert a[0]["final_abs_e"] != a[1]["final_abs_e"]


def test_cli_cluster_local(tmp_path):
    pytest.importorskip("distributed")
    out = tmp_path / "c.csv"
    r = CliRunner().invoke(
        app,
        ["sweep", "--vary", "gains.Kc=5,10", "--duration", "0.5", "--cluster", "local",
         "--jobs", "2", "--out", str(out), "--json"],
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["counts"]["completed"] == 2


def test_run_rows_refuses_one_run_not_the_task():
    rows, seconds = runner.run_rows(
        [(0, {"simulation": {"duration": 0.2}}), (1, {"initial": {"q0": [0.4, 0.0]}})]
    )
    assert rows[0]["status"] == "completed" and rows[1]["status"] == "refused"
    assert "singular" in rows[1]["message"] and seconds > 0


def test_cli_cluster_address(tmp_path):
    distributed = pytest.importorskip("distributed")
    out = tmp_path / "d.csv"
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None,
        protocol="tcp://",
    ) as lc:  # fmt: skip
        r = CliRunner().invoke(
            app,
            ["sweep", "--vary", "gains.Kc=5,10,15", "--duration", "0.5", "--cluster",
             lc.scheduler_address, "--out", str(out), "--json"],
        )  # fmt: skip
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert d["counts"]["completed"] == 3 and d["finished"]
    local, _ = runner.run_rows([(0, {"simulation": {"duration": 0.5}, "gains": {"Kc": 5}})])
    with out.open(newline="") as fh:
        row = next(x for x in csv.DictReader(fh) if x["gains.Kc"] == "5")
    assert float(row["final_abs_e"]) == local[0]["final_abs_e"]


def test_a_failing_task_is_one_error_and_earlier_rows_stay(tmp_path):
    from concurrent.futures import Future

    from robotfb.errors import RobotfbError

    class Flaky(runner._Inline):
        calls = 0

        def submit(self, items, transient):
            Flaky.calls += 1
            if Flaky.calls == 1:
                return super().submit(items, transient)
            fut = Future()
            fut.set_exception(OSError("worker lost"))
            return fut

    got = []
    items = [(i, {"simulation": {"duration": 0.2}}) for i in range(6)]
    with pytest.raises(RobotfbError, match="worker lost"):
        runner.execute(iter(items), Flaky(1), got.extend, fixed_size=2)
    assert [r["run"] for r in got] == [0, 1]


class _Elsewhere(runner._Inline):
    """A remote backend whose worker cannot open a file this process can: it refuses run 1 of
    every task with the worker's message (as a worker in another directory does)."""

    remote = True

    def submit(self, items, transient):
        from concurrent.futures import Future

        rows, seconds = runner.run_rows(items, transient, 1)
        for row, (rid, _) in zip(rows, items, strict=True):
            if rid == 1:
                row.update(runner.refused_row(rid, "[robot -> path] no such URDF file: a.urdf", []))
        fut = Future()
        fut.set_result((rows, seconds))
        return fut


def test_a_run_refused_on_a_worker_but_not_here_fails_the_sweep():
    from robotfb.errors import RobotfbError

    got = []
    items = [(i, {"simulation": {"duration": 0.2}}) for i in range(4)]
    with pytest.raises(RobotfbError, match=r"run 1 was refused on its worker but not here: "
                       r"\[robot -> path\] no such URDF file"):  # fmt: skip
        runner.execute(iter(items), _Elsewhere(1), got.extend, fixed_size=1)
    assert [r["run"] for r in got] == [0]  # the rows before it are kept, no refused row


def test_a_refusal_this_process_would_make_stays_a_row():
    got = []
    bad = {"initial": {"q0": [0.4, 0.0]}}  # singular: refused anywhere
    items = [(0, {"simulation": {"duration": 0.2}}), (2, bad)]
    assert runner.execute(iter(items), _Elsewhere(1), got.extend, fixed_size=1)
    rows = {r["run"]: r for r in got}
    assert rows[0]["status"] == "completed"
    assert rows[2]["status"] == "refused" and "singular" in rows[2]["message"]
    assert runner.client_refusal(bad) is not None
    assert runner.client_refusal({}) is None


def test_cli_sweep_exits_2_with_one_line_on_a_worker_only_refusal(tmp_path, monkeypatch):
    monkeypatch.setattr(runner, "backend", lambda cluster, jobs: _Elsewhere(1))
    out = tmp_path / "w.csv"
    r = CliRunner().invoke(
        app,
        ["sweep", "--vary", "gains.Kc=5,10", "--duration", "0.2", "--cluster", "tcp://x:1",
         "--out", str(out)],
    )  # fmt: skip
    assert r.exit_code == 2, r.output
    lines = [x for x in r.output.splitlines() if x.strip()]
    assert len(lines) == 1 and "refused on its worker but not here" in lines[0], r.output
    assert "Traceback" not in r.output
