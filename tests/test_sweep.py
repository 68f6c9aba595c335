"""robotfb sweep: rows per run, statuses, resume, Ctrl-C, CSV and Parquet, summary and plot."""

import csv
import json
import math
import signal
import subprocess
import sys
import time

import pytest
from typer.testing import CliRunner

from robotfb.cli import app
from robotfb.explore import runner, sweep
from robotfb.sim.batch import simulate_batch

cli = CliRunner()


def invoke(*args):
    return cli.invoke(app, list(args))


def read_csv(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_sweep_rows_match_single_runs(tmp_path):
    out = tmp_path / "s.csv"
    r = invoke(
        "sweep", "--vary", "gains.Kc=5:15:2", "--vary", "initial.q0[1]=0.3,0.5",
        "--duration", "1", "--out", str(out), "--jobs", "1",
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    assert "4 of 4 runs" in r.stdout and "4 completed, 0 stopped, 0 refused" in r.stdout
    rows = read_csv(out)
    assert [int(x["run"]) for x in rows] == [0, 1, 2, 3]
    assert {(x["gains.Kc"], x["initial.q0[1]"]) for x in rows} == {
        ("5.0", "0.3"), ("5.0", "0.5"), ("15.0", "0.3"), ("15.0", "0.5"),
    }  # fmt: skip
    # run 3 is Kc = 15, q0 = [0.4, 0.5]: the same as a direct run of that configuration
    res = simulate_batch(
        [{"simulation": {"duration": 1.0}, "gains": {"Kc": 15.0}, "initial": {"q0": [0.4, 0.5]}}]
    )[0]
    m = res.metrics()
    for k in ("final_abs_e", "max_abs_tau", "rms_velocity_error", "rms_abs_e_tail"):
        assert float(rows[3][k]) == m[k]
    # the ranking names its window: half of each 1 s run
    assert float(rows[3]["tail_window"]) == 0.5
    assert "rms_abs_e_tail (RMS |e| over the last 0.5 s of each run)" in " ".join(r.stdout.split())


def test_stopped_and_refused_rows(tmp_path):
    out = tmp_path / "s.csv"
    # dt = 0.05 s with Ko1 = 40 diverges; the high-gain observer refuses eps < 2.5 dt
    r = invoke(
        "sweep", "--vary", "simulation.dt=0.001,0.05",
        "--vary", "observer.name=model-free,high-gain",
        "--duration", "2", "--out", str(out), "--jobs", "1", "--json",
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    data = json.loads(r.stdout)
    rows = {(x["simulation.dt"], x["observer.name"]): x for x in read_csv(out)}
    assert rows[("0.001", "model-free")]["status"] == "completed"
    stopped = rows[("0.05", "model-free")]
    assert stopped["status"] == "stopped" and float(stopped["stop_time"]) < 2
    assert stopped["message"]
    refused = rows[("0.05", "high-gain")]
    assert refused["status"] == "refused" and "eps" in refused["message"]
    assert refused["final_abs_e"] == "nan"
    assert data["counts"] == {"completed": 2, "stopped": 1, "refused": 1, "failed": 0}
    assert data["best"][0]["simulation.dt"] == 0.001


def test_bad_input_is_one_line_exit_2(tmp_path):
    out = tmp_path / "s.csv"
    for args, msg in [
        (["--vary", "gains.Kc=-1:2:3"], "--vary gains.Kc=-1:2:3: [gains -> Kc] must be > 0"),
        (["--vary", "gains.Kc=1:2"], "a:b:n"),
        (["--vary", "gains.Kc=1:2:2", "--metric", "nope"], "--metric 'nope' is not a metric"),
        (["--vary", "gains.Kc=1:2:2", "--method", "halton"], "--method must be one of"),
        (["--vary", "gains.Kc=1:2:2", "--top", "0"], "'--top': Input should be greater than or"),
        (
            ["--vary", "gains.Kc=1:2:2", "--transient", "-1"],
            "'--transient': must be a finite number > 0 (got -1)",
        ),
    ]:
        r = invoke("sweep", *args, "--out", str(out))
        assert r.exit_code == 2, (args, r.output)
        assert msg in r.output and "Traceback" not in r.output
    r = invoke("sweep", "--vary", "gains.Kc=1:2:2", "--out", str(tmp_path / "x.txt"))
    assert r.exit_code == 2 and ".csv or .parquet" in r.output
    out.write_text("run\n")
    r = invoke("sweep", "--vary", "gains.Kc=1:2:2", "--out", str(out))
    assert r.exit_code == 2 and "--resume" in r.output
    r = invoke("sweep", "--vary", "gains.Kc=1:2:2", "--out", str(out), "--resume")
    assert r.exit_code == 2 and "columns are not this sweep's" in r.output


def test_resume_skips_rows_and_checks_they_belong(tmp_path):
    out = tmp_path / "s.csv"
    args = ["sweep", "--vary", "gains.Kc=5:20:4", "--duration", "0.5", "--jobs", "1",
            "--out", str(out), "--seeds", "2", "--json"]  # fmt: skip
    assert invoke(*args).exit_code == 0
    lines = out.read_text().splitlines()
    assert len(lines) == 9
    out.write_text("\n".join(lines[:4]) + "\n" + lines[4][:10])  # 3 rows and a cut line
    r = invoke(*args, "--resume")
    assert r.exit_code == 0, r.output
    data = json.loads(r.stdout)
    assert (data["new"], data["skipped"], data["rows"]) == (5, 3, 8)
    rows = read_csv(out)
    assert sorted(int(x["run"]) for x in rows) == list(range(8))
    assert {x["sensing.seed"] for x in rows} == {"0", "1"}
    # another sweep's file is refused
    r = invoke("sweep", "--vary", "gains.Kc=5:30:4", "--duration", "0.5", "--seeds", "2",
               "--out", str(out), "--resume")  # fmt: skip
    assert r.exit_code == 2 and "use another --out file" in r.output


def test_parquet_rows_equal_csv_rows(tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    args = ["sweep", "--vary", "gains.Ko1=20:80:3:log", "--duration", "0.5", "--jobs", "2"]
    assert invoke(*args, "--out", str(tmp_path / "s.parquet")).exit_code == 0
    assert invoke(*args, "--out", str(tmp_path / "s.csv")).exit_code == 0
    a = {r["run"]: r for r in pq.read_table(tmp_path / "s.parquet").to_pylist()}
    b = {int(r["run"]): r for r in read_csv(tmp_path / "s.csv")}
    assert sorted(a) == sorted(b) == [0, 1, 2]
    for i in a:
        assert a[i]["gains.Ko1"] == float(b[i]["gains.Ko1"])
        assert a[i]["final_abs_e"] == float(b[i]["final_abs_e"])
        assert a[i]["status"] == b[i]["status"] == "completed"


def test_plot_curve_and_heatmap(tmp_path):
    for varies, name in [
        (["gains.Kc=5:20:3"], "c.png"),
        (["gains.Kc=5:20:3", "simulation.dt=0.001,0.06"], "h.png"),
    ]:
        args = [a for v in varies for a in ("--vary", v)]
        png = tmp_path / name
        r = invoke("sweep", *args, "--duration", "1", "--jobs", "1",
                   "--out", str(tmp_path / (name + ".csv")), "--plot", str(png))  # fmt: skip
        assert r.exit_code == 0, r.output
        assert png.stat().st_size > 5000 and f"wrote {png}" in r.stdout


def test_stock_urdf_arm(tmp_path):
    out = tmp_path / "ur5.csv"
    r = invoke("sweep", "--robot", "ur5", "--vary", "gains.Ko1=20,40", "--duration", "0.3",
               "--jobs", "1", "--out", str(out), "--json")  # fmt: skip
    assert r.exit_code == 0, r.output
    rows = read_csv(out)
    assert [x["status"] for x in rows] == ["completed", "completed"]
    assert all(math.isfinite(float(x["final_abs_e"])) for x in rows)


N_INTERRUPT = 4000  # enough runs that the sweep is still running when the signal comes


def test_ctrl_c_keeps_finished_rows_and_resume_finishes(tmp_path):
    out = tmp_path / "s.csv"
    args = [
        "sweep",
        "--vary",
        f"gains.Kc=5:20:{N_INTERRUPT}",
        "--duration",
        "1",
        "--out",
        str(out),
        "--jobs",
        "2",
    ]
    code = "from robotfb.cli import main; main()"
    proc = subprocess.Popen([sys.executable, "-c", code, *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)  # fmt: skip
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if out.exists() and len(out.read_text().splitlines()) > 20:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    t0 = time.monotonic()
    _, err = proc.communicate(timeout=60)
    print(f"stopped {time.monotonic() - t0:.2f} s after SIGINT")
    assert proc.returncode == 130, err
    assert "interrupted" in err and "--resume" in err
    rows = read_csv(out)
    ids = [int(x["run"]) for x in rows]
    assert 0 < len(ids) < N_INTERRUPT and len(set(ids)) == len(ids)
    assert all(x["status"] == "completed" for x in rows)
    r = invoke(*args, "--resume", "--json")
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["skipped"] == len(ids)
    rows = read_csv(out)
    assert sorted(int(x["run"]) for x in rows) == list(range(N_INTERRUPT))


def test_plan_values_and_configs():
    p = sweep.plan({}, ["gains.Kc=1,2"], seeds=3)
    assert p.total == 6
    assert p.values(4) == {"sweep": p.fingerprint, "gains.Kc": 2, "sensing.seed": 1}
    assert p.fingerprint != sweep.plan({}, ["gains.Kc=1,2"], seeds=2).fingerprint
    assert p.config(4)["sensing"]["seed"] == 1 and p.config(4)["gains"]["Kc"] == 2
    assert runner.task_size(1000, 2) == 250 and runner.task_size(100, 2) == 50
    assert runner.task_size(5000, 4) == 250 and runner.task_size(3, 8) == 1


def test_parquet_resume_fills_the_missing_rows(tmp_path):
    pa = pytest.importorskip("pyarrow")
    import pyarrow.parquet as pq

    out = tmp_path / "s.parquet"
    args = ["sweep", "--vary", "gains.Kc=5:20:4", "--duration", "0.3", "--jobs", "1",
            "--out", str(out), "--json"]  # fmt: skip
    assert invoke(*args).exit_code == 0
    full = pq.read_table(out)
    keep = full.filter(pa.compute.is_in(full["run"], pa.array([0, 2])))
    pq.write_table(keep, out)
    r = invoke(*args, "--resume")
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["new"] == 2
    again = {x["run"]: x for x in pq.read_table(out).to_pylist()}
    assert sorted(again) == [0, 1, 2, 3]
    for x in full.to_pylist():  # the re-run rows equal the first ones
        assert again[x["run"]]["final_abs_e"] == x["final_abs_e"]


def test_out_must_be_a_writable_file(tmp_path):
    (tmp_path / "d.csv").mkdir()
    r = invoke("sweep", "--vary", "gains.Kc=1,2", "--out", str(tmp_path / "d.csv"), "--resume")
    assert r.exit_code == 2 and "is a directory" in r.output


def test_csv_store_round_trips_quoted_fields(tmp_path):
    from robotfb.explore.store import Store

    cols = ["run", "status", "message", "x"]
    st = Store(tmp_path / "q.csv", cols)
    st.open([])
    st.write([{"run": 0, "status": "refused", "message": 'a\n"b", c', "x": 0.1 + 0.2}])
    st.close()
    (row,) = Store(tmp_path / "q.csv", cols).read()
    assert row == {"run": 0, "status": "refused", "message": 'a\n"b", c', "x": 0.1 + 0.2}
    assert runner.refused_row(3, "line one\n  line two\n", [])["message"] == "line one; line two"


def test_resume_refuses_rows_of_another_base(tmp_path):
    out = tmp_path / "s.csv"
    args = ["sweep", "--vary", "gains.Kc=5,10", "--jobs", "1", "--out", str(out)]
    assert invoke(*args, "--duration", "0.3").exit_code == 0
    r = invoke(*args, "--duration", "0.4", "--resume")
    assert r.exit_code == 2 and "another base configuration" in r.output
    r = invoke(*args, "--duration", "0.3", "--resume", "--json")
    assert r.exit_code == 0 and json.loads(r.stdout)["skipped"] == 2


def test_outcome_as_a_dataframe():
    pd = pytest.importorskip("pandas")
    rows = [
        {"run": 0, "status": "completed", "gains.Kc": 5.0, "rms_abs_e_tail": 0.5},
        {"run": 1, "status": "stopped", "gains.Kc": 15.0, "rms_abs_e_tail": math.nan},
    ]
    out = sweep.Outcome(rows, new=2, skipped=0, finished=True)
    df = out.to_pandas()
    assert isinstance(df, pd.DataFrame) and df.index.name == "run"
    assert list(df.index) == [0, 1] and df.loc[0, "gains.Kc"] == 5.0
    assert df.loc[1, "status"] == "stopped"
    text = repr(out)
    assert len(text) < 120 and "2 rows" in text and "1 completed" in text


def test_ranking_names_its_window():
    from robotfb.cli.sweep import window_note

    rows = [{"tail_window": 1.5}, {"tail_window": 1.5}, {"tail_window": math.nan}]
    assert window_note(rows, "rms_abs_e_tail", 10.0) == " (RMS |e| over the last 1.5 s of each run)"
    assert window_note(rows, "rms_abs_e_rest", 2.0) == " (RMS |e| after 2 s)"
    assert window_note(rows, "rms_abs_e_transient", 2.0) == " (RMS |e| over 0-2 s)"
    assert window_note(rows, "max_abs_tau", 2.0) == ""


def test_ctrl_c_before_the_first_poll_exits_130_at_once(capsys):
    """Stop: a Ctrl-C while a command prepares (before its runner first polls) raises at once
    and interruptible() exits 130 saying nothing ran; after the first poll it is a flag."""
    import signal

    import typer

    from robotfb.cli.sweep import Stop, interruptible

    s = Stop()
    with pytest.raises(KeyboardInterrupt):
        s.handler(signal.SIGINT, None)
    s = Stop()
    assert s() is False
    s.handler(signal.SIGINT, None)  # polled: the flag, no exception
    assert s() is True
    with pytest.raises(typer.Exit) as e, interruptible() as stop:
        stop.handler(signal.SIGINT, None)
    assert e.value.exit_code == 130
    assert "interrupted while preparing: nothing was run" in capsys.readouterr().err
    with pytest.raises(KeyboardInterrupt), interruptible() as stop:
        stop()
        raise KeyboardInterrupt  # after a poll: not swallowed
