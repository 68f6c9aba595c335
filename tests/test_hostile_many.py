"""Hostile input, round 2, for the commands that run many (sweep, tune, roa, compare, clusters).

Every CLI case checks the exit code, that the message is one line naming the flag, field or
file, and that no traceback escapes. The library cases check the same refusals without the CLI.
Runs are tiny (0.05 s scenarios, a handful of runs) to keep the suite fast.
"""

from __future__ import annotations

import csv
import json
import os
import socket
import threading

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from robotfb.cli import app
from robotfb.errors import RobotfbError
from robotfb.explore import cluster, runner, spec, sweep
from robotfb.explore.store import Store

cli = CliRunner()
TINY = ["--duration", "0.05"]


def invoke(*args: str):
    return cli.invoke(app, list(args))


def refused(r, *fragments: str, code: int = 2) -> None:
    """Exit ``code``, one ``error:`` line holding every fragment, no traceback."""
    out = r.output
    assert r.exit_code == code, out
    assert "Traceback" not in out, out
    assert not isinstance(r.exception, Exception) or isinstance(r.exception, SystemExit), out
    lines = [x for x in out.splitlines() if x.startswith("error:")]
    if not lines:  # Typer's own check of an option's range, naming the option
        lines = [x.strip(" │") for x in out.splitlines() if "Invalid value for" in x]
    assert len(lines) == 1, out
    for f in fragments:
        assert f in lines[0], out


# ----------------------------------------------------------------------------------------------
# --vary: the grammar and the values


BAD_VARY = [
    ("gains.Kc", "expected KEY=SPEC"),
    ("=1:2", "expected KEY=SPEC"),
    ("gains.Kc=", "expected KEY=SPEC"),
    ("Kc=1:2:3", "inside a section"),
    ("gains..Kc=1", "dotted configuration key"),
    ("gains.Kc[x]=1", "dotted configuration key"),
    ("gains.Kc[-1]=1", "dotted configuration key"),
    ("gains.Kc=a:b:3", "must be numbers"),
    ("gains.Kc=1:2:0", "n must be >= 1"),
    ("gains.Kc=1:2:-1", "n must be >= 1"),
    ("gains.Kc=1:2:x", "whole number"),
    ("gains.Kc=1:2:2.5", "whole number"),
    ("gains.Kc=3:1:2", "a <= b"),
    ("gains.Kc=nan:1:2", "finite"),
    ("gains.Kc=1:inf:2", "finite"),
    ("gains.Kc=0:1:3:log", "a > 0"),
    ("gains.Kc=-1:1:3:log", "a > 0"),
    ("gains.Kc=1:2:3:4", "a range is"),
    ("gains.Kc=,,,", "no values"),
    ("gains.Kx=1:2:2", "[gains -> Kx]"),
    ("gains.Kc=-1:2:2", "[gains -> Kc] must be > 0"),
    ("nosuch.key=1,2", "nosuch"),
    ("initial.q0[5]=0.1", "out of range"),
    ("simulation.dt[0]=0.1", "not a vector setting"),
    ("observer.name=kalman,nosuch-observer", "nosuch-observer"),
    ("robot.name=planar2,no-such-robot", "no-such-robot"),
    ("trajectory.name=nosuch", "nosuch"),
    ("simulation.integrator=rk4,bogus", "[simulation -> integrator]"),
]


@pytest.mark.parametrize(("text", "msg"), BAD_VARY)
def test_sweep_refuses_a_bad_vary(tmp_path, text, msg):
    r = invoke("sweep", "--vary", text, *TINY, "--out", str(tmp_path / "s.csv"), "--jobs", "1")
    refused(r, "--vary", msg)
    assert not (tmp_path / "s.csv").exists()


TWICE = [
    ("initial.q0[1]=0.1", "initial.q0[01]=0.2"),
    ("initial.q0[1]=0.1", "initial.q0[001]=0.2"),
    ("gains.Kc=1", "gains.Kc=2"),
    ("initial.q0=0.3", "initial.q0[0]=0.1"),
    ("gains.Kc[0]=1", "gains.Kc=2"),
]


@pytest.mark.parametrize(("a", "b"), TWICE)
def test_one_setting_varied_twice_is_refused(tmp_path, a, b):
    r = invoke("sweep", "--vary", a, "--vary", b, *TINY, "--out", str(tmp_path / "s.csv"))
    refused(r, "--vary")
    assert "twice" in r.output or "both set" in r.output


def test_an_index_has_one_spelling_in_the_columns():
    assert spec.parse_vary("initial.q0[01]=0.1").key == "initial.q0[1]"
    assert spec.parse_vary("initial.q0[1]=0.1").key == "initial.q0[1]"


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.text(max_size=40))
def test_any_vary_text_parses_or_is_a_named_error(text):
    try:
        v = spec.parse_vary(text)
    except RobotfbError as exc:
        assert str(exc).startswith("--vary ")
        assert "\n" not in str(exc)
    else:
        assert v.path and "=" in text


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 9), st.integers(0, 4))
def test_zero_padded_indices_are_one_key(i, pad):
    text = f"initial.q0[{'0' * pad}{i}]=0.1"
    assert spec.parse_vary(text).key == f"initial.q0[{i}]"
    assert spec.parse_vary(text).index == i


@settings(max_examples=40, deadline=None)
@given(st.lists(st.integers(1, 5), min_size=1, max_size=4))
def test_lazy_grid_points_are_the_product(sizes):
    import itertools

    varies = [spec.parse_vary(f"gains.K{k}=1:2:{n}") for k, n in zip("abcd", sizes, strict=False)]
    pts = spec.lazy_points(varies, "grid", None, 0)
    full = list(itertools.product(*(v.grid() for v in varies)))
    assert len(pts) == len(full) and list(pts) == full
    assert pts[-1] == full[-1] and pts[:2] == full[:2]


@settings(max_examples=20, deadline=None)
@given(st.integers(1, 50), st.integers(0, 2**32 - 1), st.sampled_from(["random", "sobol"]))
def test_lazy_samples_are_the_list(n, seed, method):
    varies = [spec.parse_vary("gains.Kc=1:2"), spec.parse_vary("observer.name=a,b")]
    assert list(spec.lazy_points(varies, method, n, seed)) == spec.points(varies, method, n, seed)


# ----------------------------------------------------------------------------------------------
# sweep: flags, sizes, seeds, outputs, clusters


BAD_SWEEP = [
    (["--vary", "gains.Kc=1,2", "--seeds", "0"], "--seeds"),
    (["--vary", "gains.Kc=1,2", "--seeds", "-1"], "--seeds"),
    (["--vary", "gains.Kc=1,2", "--seeds", "100001"], "--seeds"),
    (["--vary", "gains.Kc=1:2", "--method", "random", "--samples", "3", "--sample-seed", "-1"],
     "--sample-seed"),
    (["--vary", "gains.Kc=1:2", "--method", "sobol", "--samples", "3", "--sample-seed",
      str(2**40)], "--sample-seed"),
    (["--vary", "gains.Kc=1:2", "--method", "random", "--samples", "0"], "--samples"),
    (["--vary", "gains.Kc=1:2", "--method", "random", "--samples", "-3"], "--samples"),
    (["--vary", "gains.Kc=1:2", "--method", "random", "--samples", "10000000"], "limit"),
    (["--vary", "gains.Kc=1:2", "--method", "random"], "--samples"),
    (["--vary", "gains.Kc=1:2"], "a:b:n"),
    (["--vary", "gains.Kc=1,2", "--method", "bogus"], "--method"),
    (["--vary", "gains.Kc=1:2:1000", "--vary", "gains.Ko1=30:60:1001"], "limit"),
    (["--vary", "gains.Kc=1:2:1000", "--vary", "gains.Ko1=30:60:100", "--seeds", "11"],
     "limit"),
    (["--vary", "gains.Kc=1,2", "--metric", "bogus"], "--metric"),
    (["--vary", "gains.Kc=1,2", "--vary", "gains.Ko1=30,40", "--vary", "gains.Ko3=1,2",
      "--plot", "p.png"], "--plot"),
    (["--vary", "gains.Kc=1,2", "--samples", "4"], "--samples"),
]  # fmt: skip


@pytest.mark.parametrize(("args", "msg"), BAD_SWEEP)
def test_sweep_refuses_bad_flags(tmp_path, monkeypatch, args, msg):
    monkeypatch.chdir(tmp_path)
    r = invoke("sweep", *args, *TINY, "--out", "s.csv", "--jobs", "1")
    refused(r, msg)
    assert not (tmp_path / "s.csv").exists()


@pytest.mark.parametrize(
    ("out", "msg"), [("s.txt", ".csv"), ("", "--out"), ("d", "directory"), ("s", ".csv")]
)
def test_sweep_refuses_bad_outputs(tmp_path, monkeypatch, out, msg):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "d").mkdir()
    (tmp_path / "d.csv").mkdir()
    r = invoke("sweep", "--vary", "gains.Kc=1,2", *TINY, "--out", out or "d.csv")
    assert r.exit_code == 2 and "Traceback" not in r.output
    assert "--out" in r.output


@pytest.mark.parametrize("address", ["", "tcp://h", "ucx://h:1", "inproc://x/1"])
def test_cli_cluster_bad_address_is_one_line(tmp_path, address):
    r = invoke("sweep", "--vary", "gains.Kc=1,2", *TINY, "--out", str(tmp_path / "s.csv"),
               "--cluster", address)  # fmt: skip
    refused(r, "--cluster")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_cluster_nothing_listening(tmp_path):
    port = _free_port()
    r = invoke("sweep", "--vary", "gains.Kc=1,2", *TINY, "--out", str(tmp_path / "s.csv"),
               "--cluster", f"tcp://127.0.0.1:{port}")  # fmt: skip
    refused(r, "--cluster", "cannot connect")


def test_cluster_port_that_is_not_a_scheduler(tmp_path, monkeypatch):
    """A server that accepts and never answers: refused after CONNECT_TIMEOUT, not a hang."""
    pytest.importorskip("distributed")
    monkeypatch.setattr(cluster, "CONNECT_TIMEOUT", 1.0)
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(8)
    conns = []
    stop = threading.Event()

    def accept() -> None:
        srv.settimeout(0.2)
        while not stop.is_set():
            try:
                conns.append(srv.accept()[0])
            except OSError:
                pass

    th = threading.Thread(target=accept, daemon=True)
    th.start()
    try:
        r = invoke("sweep", "--vary", "gains.Kc=1,2", *TINY, "--out", str(tmp_path / "s.csv"),
                   "--cluster", f"tcp://127.0.0.1:{srv.getsockname()[1]}")  # fmt: skip
    finally:
        stop.set()
        th.join()
        for c in conns:
            c.close()
        srv.close()
    refused(r, "--cluster", "no Dask scheduler answered")


# ----------------------------------------------------------------------------------------------
# resume: identity, duplicates, one writer


@pytest.fixture
def made(tmp_path):
    """A finished two-run sweep and its command line."""
    out = tmp_path / "s.csv"
    args = ["sweep", "--vary", "gains.Kc=5,10", *TINY, "--out", str(out), "--jobs", "1"]
    r = cli.invoke(app, [*args, "--json"])
    assert r.exit_code == 0, r.output
    return out, args


def test_resume_of_the_same_sweep_runs_nothing(made):
    _, args = made
    r = invoke(*args, "--resume", "--json")
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert (d["new"], d["skipped"], d["rows"]) == (0, 2, 2)


def test_resume_refuses_another_transient(made):
    out, args = made
    refused(invoke(*args, "--resume", "--transient", "0.01"), "--transient", str(out))


@pytest.mark.parametrize(
    "extra",
    [["--duration", "0.06"], ["--seed", "3"], ["--set", "stop.state_bound=1e5"],
     ["--observer", "kalman"]],
)  # fmt: skip
def test_resume_refuses_another_base(made, extra):
    out, args = made
    refused(invoke(*args, "--resume", *extra), str(out), "another")


def test_resume_refuses_another_version(made, monkeypatch):
    import robotfb

    _, args = made
    monkeypatch.setattr(robotfb, "__version__", "99.0")
    refused(invoke(*args, "--resume"), "robotfb version", "99.0")


def test_resume_refuses_rows_without_their_identity(made):
    out, args = made
    (out.parent / (out.name + ".sweep.json")).unlink()
    refused(invoke(*args, "--resume"), "no identity record")


@pytest.mark.parametrize("text", ["{", "[]", '{"identity": 3}', "\x00\xff"])
def test_resume_refuses_a_garbage_identity(made, text):
    out, args = made
    (out.parent / (out.name + ".sweep.json")).write_text(text, encoding="latin-1")
    refused(invoke(*args, "--resume"), "identity record")


def test_resume_refuses_an_edited_urdf(tmp_path):
    from pathlib import Path

    arm = tmp_path / "arm.urdf"
    src = Path(__file__).parent.parent / "examples" / "planar2.urdf"
    arm.write_text(src.read_text())
    out = tmp_path / "u.csv"
    args = ["sweep", "--robot", f"urdf:{arm}", "--vary", "gains.Kc=5,10", *TINY, "--out",
            str(out), "--jobs", "1"]  # fmt: skip
    assert invoke(*args).exit_code == 0
    arm.write_text(src.read_text().replace('damping="1', 'damping="2'))
    assert 'damping="2' in arm.read_text()
    refused(invoke(*args, "--resume"), str(out))


def test_duplicated_rows_count_once(made):
    out, args = made
    lines = out.read_text().splitlines(keepends=True)
    out.write_text("".join(lines + lines[1:2]))  # run 0 twice, as two old writers left it
    r = invoke(*args, "--resume", "--json")
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert d["rows"] == 2 and d["runs"] == 2 and d["skipped"] == 2


def test_resume_after_lost_rows_never_reports_more_than_the_runs(made):
    out, args = made
    lines = out.read_text().splitlines(keepends=True)
    out.write_text("".join(lines[:2]) + lines[2][:10])  # a torn last line
    r = invoke(*args, "--resume")
    assert r.exit_code == 0, r.output
    assert "2 of 2 runs" in r.stdout and "(1 new, 1 already there)" in r.stdout
    with out.open(newline="") as fh:
        assert sorted(int(x["run"]) for x in csv.DictReader(fh)) == [0, 1]


def test_a_second_writer_is_refused_with_the_holder(made):
    out, args = made
    holder = Store(out, ["x"])
    holder.lock()
    try:
        r = invoke(*args, "--resume")
    finally:
        holder.unlock()
    refused(r, "being written by another robotfb process", str(os.getpid()))
    assert invoke(*args, "--resume").exit_code == 0  # the lock ends with its holder


def test_two_stores_on_one_file_exclude_each_other(tmp_path):
    a, b = Store(tmp_path / "x.csv", ["run"]), Store(tmp_path / "x.csv", ["run"])
    a.lock()
    with pytest.raises(RobotfbError, match="another robotfb process"):
        b.lock()
    a.unlock()
    b.lock()
    b.unlock()


def test_existing_out_without_resume(made):
    _, args = made
    refused(invoke(*args), "exists", "--resume")


# ----------------------------------------------------------------------------------------------
# a run that fails is its row


def _failing_run_many(real):
    def run_many(runs, **kw):
        for r in runs:
            if isinstance(r, dict) and r.get("gains", {}).get("Kc") == 7:
                raise RuntimeError("plugin step exploded")
        return real(runs, **kw)

    return run_many


def test_a_failing_run_is_a_failed_row(monkeypatch):
    import robotfb.sim.batch as batch

    monkeypatch.setattr(batch, "run_many", _failing_run_many(batch.run_many))
    items = [(i, {"simulation": {"duration": 0.05}, "gains": {"Kc": k}})
             for i, k in enumerate([5, 7, 9])]  # fmt: skip
    rows, _ = runner.run_rows(items)
    assert [r["status"] for r in rows] == ["completed", "failed", "completed"]
    assert rows[1]["message"] == "RuntimeError: plugin step exploded"


def test_cli_sweep_keeps_going_past_a_failing_run(tmp_path, monkeypatch):
    import robotfb.sim.batch as batch

    monkeypatch.setattr(batch, "run_many", _failing_run_many(batch.run_many))
    out = tmp_path / "s.csv"
    r = invoke("sweep", "--vary", "gains.Kc=5,7,9", *TINY, "--out", str(out), "--jobs", "1",
               "--json")  # fmt: skip
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert d["counts"] == {"completed": 2, "stopped": 0, "refused": 0, "failed": 1}
    with out.open(newline="") as fh:
        rows = {x["gains.Kc"]: x for x in csv.DictReader(fh)}
    assert rows["7"]["status"] == "failed" and "exploded" in rows["7"]["message"]


def test_compare_a_failing_run_is_its_row(monkeypatch):
    import robotfb.analysis.compare as cmp

    def boom(runs, **kw):
        if any(s.blocks.observer.name == "kalman" for s in runs):
            raise RuntimeError("kalman plugin exploded")
        return real(runs, **kw)

    real = cmp.run_many
    monkeypatch.setattr(cmp, "run_many", boom)
    cfg = cmp.RunConfig.model_validate({"simulation": {"duration": 0.05}})
    rows = cmp.compare(cfg, ["kalman", "high-gain"])
    assert [r.name for r in rows] == ["model-free", "kalman", "high-gain"]
    assert rows[1].error == "failed: RuntimeError: kalman plugin exploded"
    assert rows[2].error is None and rows[2].runs


# ----------------------------------------------------------------------------------------------
# streaming: the summary does not hold the rows


def test_tally_keeps_the_best_and_counts():
    t = sweep.Tally("m", top=2)
    cases = [("completed", 3.0), ("stopped", 0.1), ("completed", 1.0),
             ("completed", float("nan")), ("completed", 1.0), ("failed", None)]  # fmt: skip
    rows = [{"run": i, "status": s, "m": v} for i, (s, v) in enumerate(cases)]
    for r in rows:
        t.add(r)
    assert t.n == 6 and t.counts == {"completed": 4, "stopped": 1, "refused": 0, "failed": 1}
    assert [r["run"] for r in t.best] == [2, 4]
    assert [r["run"] for r in sweep.best(rows, "m", 2)] == [2, 4]  # the list version agrees
    assert [r["run"] for r in t.not_completed] == [1, 5]


def test_plan_holds_no_point_list():
    p = sweep.plan({}, ["gains.Kc=1:2:1000", "gains.Ko1=30:60:1000"])
    assert isinstance(p.points, spec.Points) and p.total == 10**6
    assert p.points[999_999] == (2.0, 60.0) and p.points[1] == (1.0, p.points[1][1])


# ----------------------------------------------------------------------------------------------
# tune


@pytest.fixture
def storage(tmp_path):
    pytest.importorskip("optuna")
    return f"sqlite:///{tmp_path / 's.db'}"


TUNE = ["tune", "--vary", "gains.Kc=5:20", *TINY, "--trials", "2", "--transient", "0.01"]


def test_tune_refuses_a_foreign_maximize_study(storage):
    import optuna

    optuna.create_study(storage=storage, study_name="robotfb", direction="maximize")
    refused(invoke(*TUNE, "--storage", storage), "maximises")


def test_tune_refuses_a_foreign_study_with_trials(storage):
    import optuna

    s = optuna.create_study(storage=storage, study_name="robotfb")
    s.optimize(lambda t: t.suggest_float("x", 0, 1), n_trials=2)
    refused(invoke(*TUNE, "--storage", storage), "not made by robotfb tune")


@pytest.mark.parametrize(
    ("extra", "flag"),
    [(["--duration", "0.06"], "--duration"), (["--transient", "0.02"], "--transient"),
     (["--seed", "4"], "base configuration"),
     (["--require-check-gains", "--check-samples", "3"], "--require-check-gains")],
)  # fmt: skip
def test_tune_refuses_a_changed_study(storage, extra, flag):
    assert invoke(*TUNE, "--storage", storage).exit_code == 0
    r = invoke(*TUNE, "--storage", storage, *extra)
    refused(r, flag, "--study")
    assert invoke(*TUNE, "--storage", storage, *extra, "--study", "other").exit_code == 0


BAD_TUNE = [
    (["--sampler-seed", "-1"], "--sampler-seed"),
    (["--sampler-seed", str(2**40)], "--sampler-seed"),
    (["--trials", "0"], "--trials"),
    (["--trials", "10000001"], "--trials"),
    (["--check-effort", "1e9"], "--check-effort"),
    (["--check-effort", "-1"], "--check-effort"),
    (["--check-effort", "nan"], "--check-effort"),
    (["--require-check-gains", "--check-samples", "-5"], "--check-samples"),
    (["--require-check-gains", "--check-samples", "0"], "--check-samples"),
    (["--require-check-gains", "--check-samples", "10000000"], "--check-samples"),
]


@pytest.mark.parametrize(("extra", "flag"), BAD_TUNE)
def test_tune_refuses_bad_bounds(storage, extra, flag):
    refused(invoke(*TUNE, "--storage", storage, *extra), flag)


def test_tune_concurrent_creation_of_one_study(tmp_path):
    pytest.importorskip("optuna")
    from robotfb.explore import tune as tn

    storage = f"sqlite:///{tmp_path / 'c.db'}"
    got, errors = [], []

    def open_it() -> None:
        try:
            with tn._storage_lock(storage):
                got.append(tn._open_study(storage, "robotfb", 1).study_name)
        except Exception as exc:  # pragma: no cover - the failure this test guards against
            errors.append(exc)

    threads = [threading.Thread(target=open_it) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors and got == ["robotfb"] * 4


def test_tune_stop_keeps_the_trials_told(storage):
    from robotfb.explore import tune as tn

    seen = []
    res = tn.tune({"simulation": {"duration": 0.05}}, ["gains.Kc=5:20"], trials=50,
                  storage=storage, transient=0.01, batch=2, stop=lambda: len(seen) > 0,
                  progress=lambda d, t: seen.append(d) if d else None)  # fmt: skip
    assert res.new == 2 and len(res.study.trials) == 2


# ----------------------------------------------------------------------------------------------
# roa and compare


ROA = ["roa", *TINY, "--samples", "2", "--no-dt-boundary", "--theorem-samples", "0"]
BAD_ROA = [
    (["--theorem-effort", "1e9"], "--theorem-effort"),
    (["--theorem-effort", "-1"], "--theorem-effort"),
    (["--theorem-effort", "0"], "--theorem-effort"),
    (["--theorem-samples", "-5"], "--theorem-samples"),
    (["--theorem-samples", "10000000"], "--theorem-samples"),
    (["--sample-seed", "-1"], "--sample-seed"),
    (["--sample-seed", str(2**64)], "--sample-seed"),
    (["--samples", "0"], "--samples"),
    (["--samples", "-4"], "--samples"),
    (["--samples", "10000000"], "--samples"),
    (["--tail", "0"], "--tail"),
    (["--tail", "2"], "--tail"),
    (["--tol", "0"], "--tol"),
    (["--vary-initial", "bogus"], "--vary-initial"),
    (["--vary-initial", "q0=-1"], "--vary-initial"),
]


@pytest.mark.parametrize(("extra", "flag"), BAD_ROA)
def test_roa_refuses_bad_bounds(extra, flag):
    refused(invoke(*ROA, *extra), flag)


def test_roa_stop_keeps_the_samples_done():
    from robotfb.explore import roa as ra

    seen = []
    reg = ra.region({"simulation": {"duration": 0.05}}, samples=500, theorem_samples=0,
                    dt_boundary=False, stop=lambda: bool(seen),
                    progress=lambda d, t: seen.append(d))  # fmt: skip
    assert reg.interrupted and 0 < len(reg.status) < 500
    assert len(reg.offsets) == len(reg.z0) == len(reg.status)
    assert reg.as_dict()["interrupted"] is True


def test_compare_stop_returns_the_rows_so_far():
    import robotfb.analysis.compare as cmp

    cfg = cmp.RunConfig.model_validate({"simulation": {"duration": 0.05}})
    seen = []
    rows = cmp.compare(cfg, ["kalman", "high-gain"], seeds=20, stop=lambda: bool(seen),
                       progress=lambda name, i: seen.append(name))  # fmt: skip
    assert [r.name for r in rows] == ["model-free"]
    assert len(rows[0].runs) == cmp.GROUP and len(rows[0].band) == cmp.GROUP


def test_compare_seeds_zero_is_refused():
    r = invoke("compare", "--observer", "kalman", "--seeds", "0", *TINY)
    assert r.exit_code == 2 and "Traceback" not in r.output and "--seeds" in r.output


# ----------------------------------------------------------------------------------------------
# worker processes die with their parent

ORPHAN = """
import os, sys, time, multiprocessing as mp
from robotfb.sim.batch import die_with_parent

def work(parent):
    die_with_parent(parent)
    time.sleep(120)

if __name__ == "__main__":
    p = mp.get_context("fork").Process(target=work, args=(os.getpid(),))
    p.start()
    print(p.pid, flush=True)
    time.sleep(120)
"""


def _gone(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(") ", 1)[1][0] == "Z"
    except OSError:
        return True


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="needs /proc")
def test_a_worker_dies_with_its_parent_even_on_sigkill():
    import signal
    import subprocess
    import sys
    import time

    proc = subprocess.Popen([sys.executable, "-c", ORPHAN], stdout=subprocess.PIPE, text=True)
    kid = int(proc.stdout.readline())
    try:
        time.sleep(0.2)  # the worker has asked for its parent-death signal
        assert not _gone(kid)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        deadline = time.monotonic() + 10  # a bound on the wait, not a timing assertion
        while not _gone(kid) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert _gone(kid)
    finally:
        if not _gone(kid):
            os.kill(kid, signal.SIGKILL)
