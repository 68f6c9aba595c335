"""Hostile input, round 5 (issue 25): what the command lines of tests/hostile/round5.toml cannot
reach. Entry points naming a number, a function or a class of another kind (one line naming the
entry point, not an AttributeError in the build); a plugin printing to stdout under ``--json``
(stdout stays the JSON document); numpy scalars and one controller name in the library; the
stability command's dt search bounded in work; SIGTERM as Ctrl-C; outputs that are hard links
of an input; saved runs whose times do not increase or that start with a byte order mark. The
plugins: tests/data/hostile_round5_plugins.py."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from importlib.metadata import EntryPoint
from pathlib import Path

import numpy as np
import pytest

from hostile_support import run
from robotfb import registry

DATA = Path(__file__).parent / "data"
MODULE = "hostile_round5_plugins"
REF = ["--duration", "0.02", "--set", 'simulation.engine="reference"']
#: (group, entry point name, target in MODULE)
PLUGINS = [
    ("robotfb.observers", "not-a-class", "NOT_A_CLASS"),
    ("robotfb.observers", "factory", "factory"),
    ("robotfb.observers", "traj-as-obs", "Trajectory"),
    ("robotfb.observers", "chatty", "Chatty"),
    ("robotfb.observers", "chatty-ctor", "ChattyCtor"),
    ("robotfb.observers", "nan-est", "NanEstimates"),
    ("robotfb.observers", "hard-exit", "HardExit"),
    ("robotfb.controllers", "ctl-int", "NOT_A_CLASS"),
    ("robotfb.controllers", "ctl-obs", "Chatty"),
    ("robotfb.trajectories", "traj-int", "NOT_A_CLASS"),
    ("robotfb.trajectories", "traj-obs", "Chatty"),
    ("robotfb.robots", "robot-int", "NOT_A_CLASS"),
    ("robotfb.robots", "robot-traj", "Trajectory"),
]


@pytest.fixture
def plugins(monkeypatch):
    """The plugins of :data:`PLUGINS` on fresh registries of every kind."""
    monkeypatch.syspath_prepend(str(DATA))
    real = registry.entry_points

    def eps(group):
        extra = [EntryPoint(n, f"{MODULE}:{t}", g) for g, n, t in PLUGINS if g == group]
        return [*real(group=group), *extra]

    monkeypatch.setattr(registry, "entry_points", eps)
    for kind in ("observers", "controllers", "trajectories", "robots"):
        old = getattr(registry, kind)
        monkeypatch.setattr(registry, kind, registry.Registry(old.kind, old.group))


@pytest.mark.parametrize(
    ("flag", "name", "why"),
    [
        ("-o", "not-a-class", "it names int 5, not a class"),
        ("-o", "factory", "it names function factory, not a class"),
        ("-o", "traj-as-obs", "does not derive from robotfb.observers.base.ObserverBase"),
        ("--controller", "ctl-int", "it names int 5, not a class"),
        ("--controller", "ctl-obs", "does not derive from robotfb.control.base.ControllerBase"),
        ("-t", "traj-int", "it names int 5, not a class"),
        ("-t", "traj-obs", "does not derive from robotfb.trajectories.base.TrajectoryBase"),
        ("-r", "robot-int", "it names int 5, not a class"),
        ("-r", "robot-traj", "has no kinematics, mass, coriolis, gravity"),
    ],
)
def test_an_entry_point_that_is_not_a_plugin_class_is_named(plugins, flag, name, why):
    target = next(t for _, n, t in PLUGINS if n == name)
    err = run(["simulate", *REF, flag, name], 2).stderr
    assert f"(entry point {name} = {MODULE}:{target} of package ?)" in err
    assert why in err and len(err.splitlines()) == 1


@pytest.mark.parametrize("command", [["check-gains"], ["config"], ["stability"], ["warmup"]])
def test_every_command_names_a_non_class_plugin(plugins, command):
    run([*command, "-o", "not-a-class"], 2, "is not an observer plugin: it names int 5")


def test_the_listing_shows_a_non_class_plugin_as_broken(plugins):
    out = run(["observers", "--json"], 0).stdout
    items = {i["name"]: i for i in json.loads(out)["observers"]}
    assert "not a class" in items["not-a-class"]["error"]
    assert items["kalman"].get("error") is None  # the built-ins are listed as before


@pytest.mark.parametrize("name", ["chatty", "chatty-ctor"])
def test_json_stdout_is_the_document_when_a_plugin_prints(plugins, name):
    from typer.testing import CliRunner

    from robotfb.cli import app

    r = CliRunner().invoke(app, ["simulate", *REF, "-o", name, "--json"])
    assert r.exit_code == 0, r.stderr
    doc = json.loads(r.stdout)  # the whole of stdout parses
    assert "settings" in doc and "metrics" in doc
    assert "chatty plugin" in r.stderr and "chatty plugin" not in r.stdout


def test_compare_json_stdout_is_the_document_when_a_plugin_prints(plugins):
    from typer.testing import CliRunner

    from robotfb.cli import app

    r = CliRunner().invoke(app, ["compare", *REF, "-o", "chatty", "--format", "json"])
    assert r.exit_code == 0, r.stderr
    assert [o["observer"] for o in json.loads(r.stdout)["observers"]] == ["model-free", "chatty"]
    # and stdout is restored after the command: a second command prints normally
    assert "model-free" in CliRunner().invoke(app, ["observers"]).stdout


def test_nan_estimates_stop_the_run_as_failed(plugins):
    err = run(["simulate", *REF, "-o", "nan-est"], 1).stderr
    assert "non-finite" in err


def test_a_worker_that_dies_is_a_failed_run_not_bad_input(plugins, tmp_path):
    """``os._exit`` in a plugin's step kills its worker process: exit 1 (a run failed), the
    message says so and that --resume continues; the rows done are kept."""
    out = tmp_path / "s.csv"
    args = ["sweep", *REF, "--vary", "observer.name=hard-exit,model-free", "--out", out, "-j", "2"]
    err = run(args, 1).stderr
    assert "failed on its worker: BrokenProcessPool" in err and "--resume continues" in err
    assert out.read_text().startswith("run,sweep,observer.name")


# -- the library ---------------------------------------------------------------------------------


def test_numpy_integers_are_whole_numbers(monkeypatch):
    from robotfb import check_gains, compare
    from robotfb.theorem import conditions

    short = {"simulation": {"duration": 0.02}}
    a = compare(short, ["kalman"], seeds=np.int64(2))
    b = compare(short, ["kalman"], seeds=2)
    assert [r.summary()["seeds"] for r in a] == [r.summary()["seeds"] for r in b] == [2, 2]
    np.testing.assert_array_equal(a[1].result.dqh, b[1].result.dqh)
    got = {}
    monkeypatch.setattr(conditions, "check_gains", lambda setup, **kw: got.update(kw))
    check_gains(None, samples=np.int32(50), seed=np.uint8(3), effort=np.float32(0.05))
    assert got["samples"] == 50 and type(got["samples"]) is int  # passed on as Python ints
    assert got["seed"] == 3 and type(got["seed"]) is int
    with pytest.raises(TypeError, match="seeds must be a whole number"):
        compare(short, ["kalman"], seeds=np.float64(2.0))
    with pytest.raises(ValueError, match="samples must be in"):
        check_gains(None, samples=np.int64(-5))


def test_one_controller_name_is_one_controller():
    from robotfb import compare

    short = {"simulation": {"duration": 0.02}}
    one = compare(short, "kalman", controllers="pd-gravity")
    listed = compare(short, ["kalman"], controllers=["pd-gravity"])
    assert [(r.controller, r.name) for r in one] == [(r.controller, r.name) for r in listed]
    for bad in ([5], 5, {"pd-gravity": 1}):
        with pytest.raises(TypeError, match="controllers must be a list of controller names"):
            compare(short, "kalman", controllers=bad)


def test_a_run_longer_than_any_limit_is_refused_not_an_overflow():
    from robotfb import simulate
    from robotfb.errors import ConfigError

    with pytest.raises(ConfigError, match=r"duration\] = 1e\+308 s .* more than can be counted"):
        simulate({"simulation": {"duration": 1e308}})
    with pytest.raises(ConfigError, match=r"substeps\] = 1000000000000: .* at least 1.\d+e\+03 h"):
        simulate({"simulation": {"duration": 0.05, "substeps": 10**12}})


# -- stability: the dt search is bounded in work -------------------------------------------------


def _fake_checks(monkeypatch, stable_below: float):
    """``floquet.check`` replaced by a stand-in: stable at dt < ``stable_below``; records the
    dt of each check."""
    from robotfb.theorem import floquet

    seen: list[float] = []

    def check(setup, settle=None, horizon=None, progress=None):
        dt = setup.config.simulation.dt
        seen.append(dt)
        stable = dt < stable_below
        return floquet.Stability(
            dt, "STABLE" if stable else "UNSTABLE", -1.0 if stable else 1.0, (0.0, 1.0), 10,
            False, None, "stand-in", [], None, 0.0,
        )  # fmt: skip

    monkeypatch.setattr(floquet, "check", check)
    return seen


def test_the_dt_search_from_an_unstable_dt_stops_at_the_work_limit(monkeypatch):
    from robotfb.config import parse_config
    from robotfb.theorem import floquet

    seen = _fake_checks(monkeypatch, stable_below=0.0)  # never stable: searched to the limit
    cfg = parse_config({"simulation": {"duration": 1.0}})
    out = floquet.max_dt(cfg)
    dt0 = cfg.simulation.dt
    work = sum(dt0 / dt for dt in seen[1:])  # each check's samples in first-check units
    assert work <= floquet.DT_MAX_WORK < work + 2 * dt0 / min(seen)
    assert out["dt_stable"] is None and out["work_limit"].startswith("stopped at the work limit")
    assert seen == [dt0 / 2**k for k in range(len(seen))]  # halving, as before the limit


def test_the_limit_does_not_change_a_search_that_fits(monkeypatch):
    from robotfb.config import parse_config
    from robotfb.theorem import floquet

    cfg = parse_config({"simulation": {"duration": 1.0}})
    _fake_checks(monkeypatch, stable_below=0.0037)  # a boundary above dt: doubling up
    limited = floquet.max_dt(cfg)
    monkeypatch.setattr(floquet, "DT_MAX_WORK", float("inf"))
    _fake_checks(monkeypatch, stable_below=0.0037)
    free = floquet.max_dt(cfg)
    assert limited == free and limited["work_limit"] is None
    assert limited["dt_stable"] < 0.0037 <= limited["dt_unstable"]


# -- outputs -------------------------------------------------------------------------------------


def test_an_output_that_is_a_hard_link_of_the_config_is_refused(tmp_path):
    cfg = tmp_path / "cfg.toml"
    cfg.write_text("[simulation]\nduration = 0.05\n")
    os.link(cfg, tmp_path / "also.csv")
    run(["simulate", "-c", cfg, "--save", tmp_path / "also.csv"], 2, "a file this command reads")
    assert cfg.read_text() == "[simulation]\nduration = 0.05\n"  # untouched


def test_two_outputs_of_one_file_are_refused(tmp_path):
    from robotfb.cli.outputs import check_apart

    a = tmp_path / "run.csv"
    with pytest.raises(Exception, match=r"--plot .*--save writes .*run.json too"):
        check_apart({"--save": a, "--plot": tmp_path / "run.json"}, [])
    check_apart({"--save": a, "--plot": tmp_path / "run.png"}, [tmp_path / "cfg.toml"])


# -- saved runs ----------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def short_run():
    from robotfb import simulate

    return simulate({"simulation": {"duration": 0.02}})


def test_a_csv_with_a_byte_order_mark_reads_as_without(short_run, tmp_path):
    from robotfb.sim.result import SimResult

    path = tmp_path / "run.csv"
    short_run.save(path)
    plain = SimResult.load(path)
    path.write_bytes(b"\xef\xbb\xbf" + path.read_bytes())  # as a spreadsheet saves it
    marked = SimResult.load(path)
    for key in ("t", "q", "dqh", "tau"):
        np.testing.assert_array_equal(getattr(marked, key), getattr(plain, key))


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_times_that_do_not_increase_are_refused(short_run, tmp_path, suffix):
    from robotfb.sim.result import SimResult

    path = tmp_path / f"run{suffix}"
    short_run.save(path)
    res = SimResult.load(path)
    res.t[5] = res.t[3]  # an edited file: a sample repeated
    res.save(path)
    with pytest.raises(ValueError, match=r"run\.\w+: not a saved run \(the sample times t do not"):
        SimResult.load(path)


# -- SIGTERM is Ctrl-C ---------------------------------------------------------------------------


def test_sigterm_keeps_the_rows_and_exits_130(tmp_path):
    out = tmp_path / "s.csv"
    exe = Path(sys.executable).with_name("robotfb")
    cmd = [str(exe), "sweep", "--duration", "5", "--vary", "gains.Kc=1:20:400", "-j", "1",
           "--out", str(out)]  # fmt: skip
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         start_new_session=True)  # fmt: skip
    try:
        end = time.monotonic() + 120
        while time.monotonic() < end and p.poll() is None:
            if out.is_file() and len(out.read_text().splitlines()) >= 3:
                break
            time.sleep(0.05)
        assert p.poll() is None, p.communicate()
        p.send_signal(signal.SIGTERM)
        _, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 130, err
    assert "interrupted:" in err and "--resume" in err
    lines = out.read_text().splitlines()
    assert len(lines) >= 3 and all(line.count(",") == lines[0].count(",") for line in lines)


def test_animating_a_run_whose_urdf_moved_names_the_run(tmp_path):
    from robotfb import simulate

    urdf = tmp_path / "arm.urdf"
    urdf.write_bytes((Path(__file__).parent.parent / "examples" / "planar2.urdf").read_bytes())
    robot = {"name": "urdf", "path": str(urdf), "task": "planar", "axes": "xz", "frame": "tool"}
    res = simulate({"robot": robot, "simulation": {"duration": 0.01, "engine": "reference"}})
    res.save(tmp_path / "run.npz")
    urdf.unlink()  # moved since the run
    err = run(["animate", tmp_path / "run.npz", "-o", tmp_path / "a.html"], 2).stderr
    assert err.startswith(f"error: {tmp_path / 'run.npz'}: the robot of its configuration: ")
    assert "no such URDF file" in err and not (tmp_path / "a.html").exists()
