"""Command-line options shared by the commands: --set, --q0, `robotfb config`, --version,
-h, completion, listing --json, compare formats, simulate's output modes."""

import csv
import io
import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from robotfb.cli import app
from robotfb.cli.overrides import given, layer, parse_value

runner = CliRunner()
IIWA = str(Path(__file__).parent / "data" / "iiwa7_nomesh.urdf")


def invoke(*args, **kw):
    return runner.invoke(app, list(args), **kw)


def test_set_values_are_toml_or_strings():
    assert parse_value("40") == 40 and parse_value("[1, 2.5]") == [1, 2.5]
    assert parse_value("true") is True and parse_value("tool0") == "tool0"
    assert parse_value('"x y"') == "x y"
    sets = given({}, ["gains.Ko1=60", "robot.frame=tool0", "observers.high-gain.eps=0.02"])
    assert layer({}, None, sets)[0] == {
        "gains": {"Ko1": 60},
        "robot": {"frame": "tool0"},
        "observers": {"high-gain": {"eps": 0.02}},
    }


def test_set_changes_the_run_and_q0_sets_the_initial_joints():
    r = invoke(
        "simulate", "--duration", "0.5", "--set", "gains.Ko1=60", "--q0", "0.3,0.5", "--json"
    )
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)["settings"]
    assert s["gains"]["Ko1"] == [60.0, 60.0]
    assert s["gains"]["Ko2"] == [59.0, 59.0]  # still derived: alpha (Ko1 - alpha)
    assert s["initial"]["q0 [rad]"] == [0.3, 0.5]


@pytest.mark.parametrize(
    ("item", "text"),
    [
        ("gains.Ko1=-3", "error: --set gains.Ko1=-3: [gains -> Ko1] must be > 0 (got -3)"),
        ("gains.Kx=1", "error: --set gains.Kx=1: [gains -> Kx] is not a known setting"),
        ("gains", "error: --set gains: expected KEY=VALUE"),
        ("simulation.dt=fast", "error: --set simulation.dt=fast: [simulation -> dt]"),
    ],
)
def test_set_errors_name_the_set(item, text):
    r = invoke("simulate", "--set", item)
    assert r.exit_code == 2
    assert r.stderr.startswith(text), r.stderr
    assert "Traceback" not in r.output


def test_set_on_a_plugin_option_is_named_when_the_robot_refuses_it():
    r = invoke("simulate", "--robot", f"urdf:{IIWA}", "--set", "robot.frame=nope")
    assert r.exit_code == 2
    assert r.stderr.startswith("error: --set robot.frame=nope: [robot -> frame] no frame 'nope'")


def test_config_reproduces_the_run_bit_for_bit(tmp_path):
    for robot in (f"urdf:{IIWA}", "planar2"):
        toml = tmp_path / "run.toml"
        r = invoke("config", "--robot", robot, "--duration", "0.5", "--out", str(toml))
        assert r.exit_code == 0, r.output
        text = toml.read_text()
        assert "[gains]" in text and "Kc =" in text
        a, b = tmp_path / "a.npz", tmp_path / "b.npz"
        ra = invoke("simulate", "--robot", robot, "--duration", "0.5", "--save", str(a), "-q")
        rb = invoke("simulate", "--config", str(toml), "--save", str(b), "-q")
        assert ra.exit_code == 0 and rb.exit_code == 0, rb.output
        with np.load(a) as za, np.load(b) as zb:
            for key in ("t", "q", "dq", "qh", "dqh", "e", "tau"):
                np.testing.assert_array_equal(za[key], zb[key])


def test_config_written_elsewhere_finds_a_relative_urdf(tmp_path, monkeypatch):
    monkeypatch.chdir(Path(__file__).parent.parent)
    toml = tmp_path / "sub" / "run.toml"
    r = invoke(
        "config", "--robot", "urdf:tests/data/iiwa7_nomesh.urdf", "--duration", "0.1",
        "--out", str(toml),
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    assert f'path = "{Path(IIWA).resolve()}"' in toml.read_text()
    monkeypatch.chdir(tmp_path)
    assert invoke("simulate", "--config", str(toml), "-q").exit_code == 0


def test_config_prints_the_robot_defaults():
    r = invoke("config", "--robot", f"urdf:{IIWA}")
    assert r.exit_code == 0
    out = r.stdout
    for text in ('frame = "link_ee"', "q0 = [", "substeps = 1", "# q0: neutral configuration"):
        assert text in out, text
    import tomllib

    data = tomllib.loads(out)
    assert len(data["gains"]["Kc"]) == 7 and data["simulation"]["duration"] == 20.0


def test_check_gains_takes_robot_and_set():
    r = invoke(
        "check-gains", "--samples", "20", "--effort", "0.01", "--set", "gains.Kc=20",
        "--q0", "0.4,0.5", "--json",
    )  # fmt: skip
    assert r.exit_code in (0, 1, 3), r.output  # PASS, FAIL, INCONCLUSIVE: not an input error
    out = json.loads(r.stdout)
    assert out["gains"]["Kc"] == [20.0, 20.0]
    bad = invoke("check-gains", "--set", "gains.Kc=-1")
    assert bad.exit_code == 2 and "--set gains.Kc=-1" in bad.stderr


def test_version_short_help_and_completion():
    from importlib.metadata import version

    r = invoke("--version")
    assert r.exit_code == 0 and r.stdout.strip() == f"robotfb {version('robotfb')}"
    h = invoke("simulate", "-h")
    assert h.exit_code == 0 and "--set" in h.stdout and "[default:" in h.stdout
    top = invoke("--help")
    assert "--install-completion" in top.stdout


@pytest.mark.parametrize("kind", ["robots", "observers", "trajectories"])
def test_listing_json(kind):
    r = invoke(kind, "--json")
    assert r.exit_code == 0
    data = json.loads(r.stdout)
    names = [x["name"] for x in data[kind]]
    assert names and all(isinstance(n, str) for n in names)
    assert "trajectorys" not in invoke(kind).stdout


def test_compare_table_fits_80_columns_and_formats():
    args = ["compare", "--all", "--duration", "0.5"]
    r = invoke(*args, env={"COLUMNS": "80"})
    assert r.exit_code == 0, r.output
    lines = r.stdout.splitlines()
    table = lines[: lines.index("")]
    assert max(len(x) for x in r.stdout.splitlines()) <= 80
    assert "..." not in r.stdout and "…" not in r.stdout
    assert table[0] == "Observers on planar2 / paper"
    rule = next(i for i, x in enumerate(table) if x.startswith("---"))
    assert table[rule + 1].startswith("model-free")  # the baseline first
    c = invoke(*args, "--format", "csv")
    rows = list(csv.DictReader(io.StringIO(c.stdout)))
    assert rows[0]["observer"] == "model-free" and len(rows) >= 6
    assert float(rows[0]["final_abs_e"]) > 0
    assert float(rows[0]["tail_window"]) == 0.25  # half of the 0.5 s run, named
    assert "tail: the last 0.25 s of each run" in " ".join(r.stdout.split())
    md = invoke(*args, "--format", "markdown")
    assert md.stdout.splitlines()[2].startswith("| model-free |")
    js = invoke(*args, "--format", "json")
    assert json.loads(js.stdout)["observers"][0]["observer"] == "model-free"
    bad = invoke(*args, "--format", "xml")
    assert bad.exit_code == 2 and "--format xml" in bad.stderr


def test_simulate_default_output_is_metrics_and_differences():
    r = invoke("simulate", "--duration", "1")
    assert r.exit_code == 0
    out = r.stdout
    assert out.index("Metrics") < out.index("Differs from the paper")
    assert "simulation.duration" in out and "Settings" not in out
    q = invoke("simulate", "--duration", "1", "--quiet")
    assert q.exit_code == 0 and q.stdout == ""


def test_compile_pending_is_false_once_the_loop_is_loaded():
    from robotfb.cli.progress import compile_pending
    from robotfb.config import parse_config
    from robotfb.sim.build import build
    from robotfb.sim.simulate import run

    setup = build(parse_config({"simulation": {"duration": 0.01}}))
    run(setup)  # compiles or loads the planar2 loop in this process
    assert compile_pending(setup) is False
    ref = build(parse_config({"simulation": {"duration": 0.01, "engine": "reference"}}))
    assert compile_pending(ref) is False  # the reference loop compiles nothing


def test_compare_table_with_seeds_shows_the_std_below_each_row():
    r = invoke("compare", "-o", "kalman", "--duration", "0.3", "--seeds", "2", "--noise", "1e-4")
    assert r.exit_code == 0, r.output
    lines = r.stdout.splitlines()
    assert max(len(x) for x in lines) <= 80
    i = next(k for k, x in enumerate(lines) if x.startswith("kalman"))
    assert lines[i + 1].startswith("  +- std")
    assert "mean and standard deviation over 2 seeds" in r.stdout


def test_help_lists_whole_command_summaries():
    r = CliRunner().invoke(app, ["--help"])
    assert r.exit_code == 0
    flat = " ".join(r.stdout.split())
    assert (
        "simulate Simulate the closed loop (default: the paper's Section V scenario on planar2)."
        in flat
    )
    assert "largest converging dt." in flat and "..." not in r.stdout.split("Commands:")[1]


def test_shell_completion_of_names_and_formats():
    from robotfb.cli.common import complete_observer, complete_robot, complete_trajectory
    from robotfb.cli.compare import complete_format
    from robotfb.cli.sweep import complete_method

    assert complete_robot("ur") == ["ur5", "urdf", "urdf:"]
    assert "model-free" in complete_observer("") and complete_observer("ka") == ["kalman"]
    assert complete_trajectory("ci") == ["circle"]
    assert complete_method("") == ["grid", "random", "sobol"]
    assert complete_format("m") == ["markdown"] and complete_format("") == [
        "table",
        "markdown",
        "csv",
        "json",
    ]
    env = {"_ROBOTFB_COMPLETE": "complete_bash", "COMP_WORDS": "robotfb compare --format c",
           "COMP_CWORD": "3"}  # fmt: skip
    r = CliRunner().invoke(app, [], env=env, prog_name="robotfb")
    assert r.stdout.split() == ["csv"]
