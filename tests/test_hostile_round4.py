"""Hostile plugins, round 4 (issue 25): failures of plugin code the earlier rounds did not reach.

A plugin's ``sys.exit`` (constructor, Python step, trajectory) is its failure, not the command's
exit 0; a step returning the wrong shape, None or two values, and a trajectory whose derivatives
have the wrong shape or count, are named with the plugin; a failure in plugin code outside a run
(check-gains, stability, roa's preparation) is named by the command line's error handler; two
kinds of plugin in one module are told apart; in compare, sweep and roa a plugin's failure is
that run's row. The plugins: tests/data/hostile_round4_plugins.py. The corpus of command lines
is tests/hostile/round4.toml (run by tests/test_hostile.py)."""

from __future__ import annotations

import json
from importlib.metadata import EntryPoint
from pathlib import Path

import pytest

from hostile_support import run
from robotfb import registry
from robotfb.registry import PluginError

DATA = Path(__file__).parent / "data"
MODULE = "hostile_round4_plugins"
OBSERVERS = {
    "step-exits": "StepExits",
    "ctor-exits": "CtorExits",
    "wrong-shape": "WrongShape",
    "returns-none": "ReturnsNone",
    "two-values": "TwoValues",
    "read-only-name": "ReadOnlyName",
}
TRAJECTORIES = {
    "traj-raises": "TrajRaises",
    "traj-exits": "TrajExits",
    "traj-doubled": "TrajDoubled",
    "traj-two-arrays": "TrajTwoArrays",
    "traj-ctor-raises": "TrajCtorRaises",
}
#: the Python observers run on the reference engine, briefly
REF = ["--duration", "0.02", "--set", 'simulation.engine="reference"']
SHORT = ["--duration", "0.05"]


@pytest.fixture
def plugins(monkeypatch):
    """Both kinds registered from one module, on fresh observer and trajectory registries."""
    monkeypatch.syspath_prepend(str(DATA))
    extra = {
        "robotfb.observers": [
            EntryPoint(n, f"{MODULE}:{c}", "robotfb.observers") for n, c in OBSERVERS.items()
        ],
        "robotfb.trajectories": [
            EntryPoint(n, f"{MODULE}:{c}", "robotfb.trajectories") for n, c in TRAJECTORIES.items()
        ],
    }
    real = registry.entry_points
    monkeypatch.setattr(
        registry, "entry_points", lambda group: [*real(group=group), *extra.get(group, [])]
    )
    for kind in ("observers", "trajectories"):
        old = getattr(registry, kind)
        monkeypatch.setattr(registry, kind, registry.Registry(old.kind, old.group))


def _named(kind: str, name: str, cls: str) -> str:
    return f"{kind} plugin {name!r} (entry point {name} = {MODULE}:{cls} of package ?)"


@pytest.mark.parametrize(
    ("name", "exit", "reason"),
    [
        ("step-exits", 1, "failed during the run: SystemExit: 0"),
        ("ctor-exits", 2, "failed while the run was built: SystemExit: 0"),
        ("wrong-shape", 1, "its step returned tuple (could not broadcast"),
        ("returns-none", 1, "its step returned NoneType"),
        ("two-values", 1, "expected (state, qh, qh') of sizes 4, 2, 2"),
        ("read-only-name", 2, "AttributeError"),
    ],
)
def test_a_failing_observer_is_named(plugins, name, exit, reason):
    err = run(["simulate", *REF, "-o", name], exit).stderr
    assert _named("observer", name, OBSERVERS[name]) in err and reason in err
    assert len(err.splitlines()) == 1


@pytest.mark.parametrize(
    ("name", "exit", "reason"),
    [
        ("traj-raises", 1, "failed during the run: ArithmeticError: the trajectory overflowed"),
        ("traj-exits", 2, "failed while the run was built: SystemExit: 0"),
        ("traj-doubled", 2, "derivatives(t, 2)[0] has shape (4, 2) at 2 times; expected (2, 2)"),
        ("traj-two-arrays", 2, "returned tuple of length 2; expected the three arrays"),
        ("traj-ctor-raises", 2, "LookupError: no such waypoint table"),
    ],
)
def test_a_failing_trajectory_is_named_not_its_neighbour(plugins, name, exit, reason):
    """The module holds observers too: the message names the trajectory that failed."""
    err = run(["simulate", *SHORT, "-t", name], exit).stderr
    assert _named("trajectory", name, TRAJECTORIES[name]) in err and reason in err
    assert "observer plugin" not in err


@pytest.mark.parametrize(
    "args",
    [
        ["check-gains", "-t", "traj-raises"],
        ["stability", *SHORT, "-t", "traj-raises", "--no-roa", "--no-max-dt"],
        ["roa", *SHORT, "-t", "traj-raises", "--samples", "2", "--theorem-samples", "0"],
    ],
    ids=["check-gains", "stability", "roa"],
)
def test_plugin_code_outside_a_run_is_named(plugins, args):
    err = run(args, 1).stderr
    assert _named("trajectory", "traj-raises", "TrajRaises") in err
    assert "ArithmeticError: the trajectory overflowed" in err


@pytest.mark.parametrize("name", ["ctor-exits", "read-only-name"])
def test_check_gains_names_a_failing_constructor(plugins, name):
    run(["check-gains", "-o", name], 2, _named("observer", name, OBSERVERS[name]))


def test_debug_adds_the_traceback(plugins):
    from typer.testing import CliRunner

    from robotfb.cli import app

    r = CliRunner().invoke(app, ["--debug", "check-gains", "-t", "traj-raises"])
    assert r.exit_code == 1 and "Traceback" in r.stderr and MODULE in r.stderr


def test_an_exiting_step_is_its_row_in_compare(plugins):
    out = run(["compare", *REF, "-o", "step-exits", "-o", "kalman", "--json"], 0).stdout
    rows = {r["observer"]: r for r in json.loads(out)["observers"]}
    assert "observer plugin 'step-exits'" in rows["step-exits"]["error"]
    assert "SystemExit: 0" in rows["step-exits"]["error"]
    assert rows["kalman"]["error"] is None


def test_a_failing_trajectory_is_each_rows_message_in_compare(plugins):
    out = run(["compare", *SHORT, "-t", "traj-raises", "-o", "kalman", "--json"], 0).stdout
    rows = json.loads(out)["observers"]
    assert all("trajectory plugin 'traj-raises'" in r["error"] for r in rows)


def test_an_exiting_step_is_its_row_in_a_sweep(plugins, tmp_path):
    out = tmp_path / "s.csv"
    args = ["sweep", *REF, "--vary", "observer.name=step-exits,kalman", "--out", out, "-j", "1"]
    run(args, 0)
    import csv

    rows = {r["observer.name"]: r for r in csv.DictReader(out.open())}
    assert (
        rows["step-exits"]["status"] == "failed"
        and "SystemExit: 0" in rows["step-exits"]["message"]
    )
    assert rows["kalman"]["status"] == "completed"


def test_a_failing_trajectory_names_itself_in_sweep_rows(plugins, tmp_path):
    out = tmp_path / "s.csv"
    run(
        ["sweep", *SHORT, "-t", "traj-raises", "--vary", "gains.Kc=1,2", "--out", out, "-j", "1"], 0
    )
    import csv

    rows = list(csv.DictReader(out.open()))
    assert [r["status"] for r in rows] == ["failed", "failed"]
    assert all("trajectory plugin 'traj-raises'" in r["message"] for r in rows)


def test_roa_counts_a_plugins_failure_as_failed(plugins):
    r = run(["roa", *REF, "-o", "wrong-shape", "--samples", "2", "--theorem-samples", "0"], 0)
    assert "0 refused, 2 failed" in r.stdout
    assert r.stderr.startswith("failed: observer plugin 'wrong-shape'")


def test_the_library_raises_the_plugins_error(plugins):
    from robotfb import simulate

    with pytest.raises(PluginError, match="step-exits"):
        simulate(
            {
                "observer": {"name": "step-exits"},
                "simulation": {"duration": 0.02, "engine": "reference"},
            }
        )


def test_a_plugins_exit_is_not_mistaken_for_ctrl_c():
    """The command line's own Ctrl-C exit (raised by its SIGINT handler) passes through."""
    from robotfb.cli import _interrupted

    def stepping():
        _interrupted(2, None)

    with pytest.raises(SystemExit) as info, registry.blame([object()]):
        stepping()
    assert info.value.code == 130 and registry.is_interrupt(info.value)


# -- the library API ----------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"radius": -1}, ValueError, "radius must be a number > 0"),
        ({"radius": float("nan")}, ValueError, "radius"),
        ({"kn": float("nan")}, ValueError, "kn must be a finite number > 0"),
        ({"kn": 0}, ValueError, "kn"),
        ({"sigma_floor": float("inf")}, ValueError, "sigma_floor"),
        ({"tol": 0.0}, ValueError, "tol"),
        ({"margin": -0.5}, ValueError, "margin must be a finite number >= 0"),
        ({"radius": "1"}, TypeError, "radius must be a number"),
        ({"kn": True}, TypeError, "kn must be a number"),
    ],
)
def test_check_gains_refuses_what_ran_forever(kwargs, error, match):
    """Before: radius=-1 and kn=nan ran until killed (no bound met)."""
    from robotfb import check_gains

    with pytest.raises(error, match=match):
        check_gains(None, **kwargs)


@pytest.mark.parametrize(
    ("seeds", "error"), [(0, ValueError), (-1, ValueError), (10**9, ValueError), ("3", TypeError)]
)
def test_compare_refuses_a_bad_seed_count(seeds, error):
    """Before: 0 and -1 gave an empty comparison, 10**9 ran until killed."""
    from robotfb import compare

    with pytest.raises(error, match="seeds"):
        compare({"simulation": {"duration": 0.02}}, ["kalman"], seeds=seeds)


@pytest.fixture(scope="module")
def short_run():
    from robotfb import simulate

    return simulate({"simulation": {"duration": 0.02}})


@pytest.mark.parametrize("dpi", [100000, 601, 0, -1, True])
def test_a_figure_has_a_bounded_resolution(short_run, tmp_path, dpi):
    """Before: dpi=100000 raised MemoryError from matplotlib's renderer."""
    with pytest.raises(ValueError, match=r"dpi must be in 10\.\.600"):
        short_run.plot(tmp_path / "p.png", dpi=dpi)
    assert not (tmp_path / "p.png").exists()


@pytest.mark.parametrize("name", ["run.csv", "run.npz"])
def test_saving_onto_a_fifo_is_refused(short_run, tmp_path, name):
    """Before: the write blocked until something read the FIFO."""
    import os

    os.mkfifo(tmp_path / name)
    with pytest.raises(ValueError, match="exists and is not a regular file"):
        short_run.save(tmp_path / name)


def test_saving_a_csv_whose_sidecar_is_a_fifo_is_refused(short_run, tmp_path):
    import os

    os.mkfifo(tmp_path / "run.json")
    with pytest.raises(ValueError, match=r"run\.json: exists and is not a regular file"):
        short_run.save(tmp_path / "run.csv")


@pytest.mark.parametrize(("group", "max_rows"), [(3, 4), (7, 5), (1, 2), (10, 3), (5, 100)])
def test_a_parquet_run_is_strided_row_group_by_row_group(short_run, tmp_path, group, max_rows):
    """Every stride-th row of the whole file, read a row group at a time (before: the whole
    table was assembled first, so plotting a huge Parquet run held it all)."""
    import numpy as np
    import pyarrow.parquet as pq

    from robotfb.runfile import read_run

    path = short_run.save(tmp_path / "run.parquet")
    table = pq.read_table(path)
    pq.write_table(table, path, row_group_size=group)  # many row groups, metadata kept
    assert pq.ParquetFile(path).num_row_groups > 1
    res, stride, total = read_run(path, max_rows)
    whole = np.column_stack([table.column(n).to_numpy() for n in table.column_names])
    assert total == len(whole) and stride == -(-total // max_rows)
    np.testing.assert_array_equal(res.t, whole[::stride, 0])
    np.testing.assert_array_equal(res.q[:, 1], whole[::stride, 2])


@pytest.mark.parametrize("name", ["huge.csv", "huge_after_header.csv"])
def test_a_csv_run_without_newlines_is_refused_unread(tmp_path, name):
    """A saved-run CSV with a line of 100 MB (a sparse file): refused after reading at most
    16 MiB of it (before: the line was read whole; a 1 GB one took 2 GB of memory)."""
    import tracemalloc

    from robotfb.runfile import MAX_META_BYTES, load_run

    path = tmp_path / name
    with open(path, "wb") as f:
        if name == "huge_after_header.csv":
            f.write(b"t,q1\n")
        f.truncate(100_000_000)
    tracemalloc.start()
    try:
        with pytest.raises(ValueError, match="a line longer than 16777216 characters"):
            load_run(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 4 * MAX_META_BYTES
