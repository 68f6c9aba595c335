"""The CLI through Typer's CliRunner: what it prints, what it writes, its exit codes."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from robotfb.cli import app

runner = CliRunner()


def invoke(*args):
    return runner.invoke(app, list(args))


def test_simulate_prints_tables():
    r = invoke("simulate", "--robot", "planar2", "--duration", "2", "--settings")
    assert r.exit_code == 0, r.output
    out = r.stdout
    assert out.index("Metrics") < out.index("Settings")  # metrics first
    for text in (
        "Settings",
        "Metrics",
        "planar2",
        "model-free",
        "max |e|",
        "RMS |qh' - q'|",
        "real-time factor",
        "completed",
        "derived: alpha (Ko1 - alpha I)",
        "l2 [m] (not in the",
    ):
        assert text in out, text


def test_simulate_json_is_only_json():
    r = invoke("simulate", "--duration", "1.5", "--json")
    assert r.exit_code == 0
    data = json.loads(r.stdout)
    m = data["metrics"]
    assert m["completed"] is True
    assert m["simulated_time"] == pytest.approx(1.5)
    assert m["samples"] == 1501
    assert 0 < m["final_abs_e"] < m["max_abs_e"]
    assert data["settings"]["gains"]["Ko2"] == [39.0, 39.0]
    assert data["settings"]["duration [s]"] == 1.5


def test_simulate_save_csv_and_plot(tmp_path):
    csv, png = tmp_path / "run.csv", tmp_path / "figs.png"
    r = invoke("simulate", "--duration", "1", "--save", str(csv), "--plot", str(png))
    assert r.exit_code == 0, r.output
    assert f"wrote {csv}" in r.stdout and f"wrote {tmp_path / 'run.json'}" in r.stdout
    assert json.loads((tmp_path / "run.json").read_text())["columns"]["t"] == "s"
    header = csv.read_text().splitlines()[0].split(",")
    assert header == [
        "t",
        "q1",
        "q2",
        "dq1",
        "dq2",
        "qh1",
        "qh2",
        "dqh1",
        "dqh2",
        "x1",
        "x2",
        "xd1",
        "xd2",
        "e1",
        "e2",
        "tau1",
        "tau2",
    ]
    table = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert table.shape == (1001, 17)
    np.testing.assert_allclose(table[:, 13], table[:, 11] - table[:, 9], atol=1e-9)  # e = xd - x
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert png.stat().st_size > 20_000


def test_simulate_save_npz(tmp_path):
    f = tmp_path / "run.npz"
    r = invoke("simulate", "--duration", "0.5", "--save", str(f))
    assert r.exit_code == 0
    with np.load(f) as z:
        series = {"t", "q", "dq", "qh", "dqh", "x", "xd", "e", "tau"}
        meta = {"config_toml", "settings_json", "units_json", "columns_json", "status_json"}
        assert set(z.files) == series | meta
        assert z["q"].shape == (501, 2)


def test_bad_save_extension():
    r = invoke("simulate", "--save", "out.txt")
    assert r.exit_code == 2
    assert "must end in .csv or .npz" in r.stderr
    assert "Traceback" not in r.output


@pytest.mark.parametrize(
    ("opt", "name", "suggestion"),
    [
        ("--robot", "planr2", "planar2"),
        ("--observer", "model-fre", "model-free"),
        ("--trajectory", "papr", "paper"),
    ],
)
def test_unknown_names_suggest(opt, name, suggestion):
    r = invoke("simulate", opt, name)
    assert r.exit_code == 2
    assert f"did you mean '{suggestion}'" in r.stderr
    assert "Traceback" not in r.output


def test_diverged_run_exit_1_and_saves(tmp_path):
    f = tmp_path / "partial.csv"
    png = tmp_path / "partial.png"
    cfg = _cfg(
        tmp_path,
        '[observer]\nname = "kalman"\n[trajectory]\ncenter = [0.0, 1.05]\n'
        "[simulation]\nduration = 20\n",
    )
    r = invoke("simulate", "--config", str(cfg), "--save", str(f), "--plot", str(png))
    assert r.exit_code == 1
    assert "run stopped at t = 1.868 s: Jacobian near singular" in r.stderr
    assert "smallest singular value" in r.stderr
    assert "STOPPED at t = 1.868 s" in r.stdout  # the summary is still printed
    assert np.loadtxt(f, delimiter=",", skiprows=1).shape[0] == 1868
    assert png.exists()


def test_singular_q0_is_an_input_error(tmp_path):
    r = invoke("simulate", "--config", str(_cfg(tmp_path, "[initial]\nq0 = [0.4, 0.0]\n")))
    assert r.exit_code == 2
    assert "[initial -> q0] [0.4, 0.0] is singular: cond(J) =" in r.stderr
    assert "Traceback" not in r.output


def test_diverged_run_summarised(tmp_path):
    cfg = _cfg(tmp_path, "[gains]\nKo1 = 1000\n[simulation]\ndt = 0.01\nduration = 5\n")
    f = tmp_path / "p.npz"
    r = invoke("simulate", "--config", str(cfg), "--save", str(f), "--json")
    assert r.exit_code == 1
    m = json.loads(r.stdout)["metrics"]
    assert m["completed"] is False and m["stop_time"] == pytest.approx(0.03)
    assert "beyond bound" in m["stop_cause"]
    with np.load(f) as z:
        assert z["t"].size == 3


def _cfg(tmp_path, text):
    p = tmp_path / "cfg.toml"
    p.write_text(text)
    return p


def test_config_file_and_override(tmp_path):
    cfg = _cfg(tmp_path, "[simulation]\nduration = 0.2\ndt = 0.002\n")
    r = invoke("simulate", "--config", str(cfg), "--dt", "0.001", "--json")
    assert r.exit_code == 0
    s = json.loads(r.stdout)["settings"]
    assert s["duration [s]"] == 0.2
    assert s["dt [s] (sample period, not in the paper)"] == 0.001


def test_config_error_is_one_line(tmp_path):
    cfg = _cfg(tmp_path, "[gains]\nKo1 = -3\n")
    r = invoke("simulate", "--config", str(cfg))
    assert r.exit_code == 2
    assert r.stderr.strip() == f"error: {cfg}: [gains -> Ko1] must be > 0 (got -3)"


def test_debug_shows_traceback(tmp_path):
    cfg = _cfg(tmp_path, "[gains]\nKo1 = -3\n")
    r = invoke("--debug", "simulate", "--config", str(cfg))
    assert r.exit_code == 2  # --debug adds the traceback and keeps the exit code
    assert "Traceback (most recent call last)" in r.stderr
    assert "robotfb.errors.ConfigError" in r.stderr
    assert r.stderr.strip().endswith(f"error: {cfg}: [gains -> Ko1] must be > 0 (got -3)")


@pytest.mark.parametrize(
    ("cmd", "name", "desc"),
    [
        ("robots", "planar2", "planar 2-link"),
        ("observers", "model-free", "(24)-(25)"),
        ("trajectories", "paper", "(64)"),
    ],
)
def test_listings(cmd, name, desc):
    r = invoke(cmd)
    assert r.exit_code == 0
    assert name in r.stdout and "robotfb" in r.stdout and desc in r.stdout


def test_check_gains_paper_fails_exit_1():
    r = invoke("check-gains", "--effort", "0.03")
    assert r.exit_code == 1
    out = r.stdout
    for text in (
        "Bounds (certified)",
        "Conditions of Theorem 1",
        "(48) joint 1",
        "(51)",
        "(52)",
        "fails",
        "Witness states",
        "Sensitivity to the sigma floor",
        "verdict: FAIL",
        "sufficient, not necessary",
    ):
        assert text in out, text
    assert r.stderr == ""  # no RuntimeWarning, no progress left behind


def test_check_gains_json(tmp_path):
    r = invoke("check-gains", "--effort", "0.02", "--kn", "0.7", "--json")
    assert r.exit_code == 1
    data = json.loads(r.stdout)
    assert data["verdict"] == "fail" and data["kn"] == 0.7 and data["kn_source"] == "--kn"
    names = [c["name"] for c in data["conditions"]]
    assert names[:4] == ["(48) joint 1", "(48) joint 2", "(51)", "(52)"]
    lo, hi = data["bounds"]["rho_c"]["bracket"]
    assert 0 < lo <= hi and "branch-and-bound" in data["bounds"]["rho_c"]["how"]
    c52 = data["conditions"][3]
    assert c52["rhs"][0] == pytest.approx(1 + 0.7 * lo**2) and c52["status"] == "fails"
    assert data["witnesses"]["rho_c"]["certified_value"] == lo


#: a start on the desired path (q0 = qd(0)), the observer at rest: a small V(0), so the
#: region with sigma floor 0.2 is certified forward invariant (issue 26)
ON_PATH = '[initial]\nq0 = [0.013970666831298884, 1.724174767533789]\nobserver_init = "at-rest"\n'


def test_check_gains_suggest_then_pass_exit_0(tmp_path):
    cfg = _cfg(tmp_path, ON_PATH)
    floor = ("--sigma-floor", "0.2")
    r = invoke("check-gains", str(cfg), "--effort", "0.1", *floor, "--suggest", "--json")
    data = json.loads(r.stdout)
    sug = data["suggestion"]
    assert sug["found"] is True and sug["check"]["verdict"] == "pass"
    assert sug["check"]["region"]["invariance_certified"] is True
    good = _cfg(tmp_path, ON_PATH + sug["toml"] + "\n")
    r2 = invoke("check-gains", str(good), "--effort", "0.1", *floor, "--no-sensitivity")
    assert r2.exit_code == 0, r2.stdout
    assert "verdict: PASS" in r2.stdout
    # the printed gains are the ones checked, and (52) holds with the certified upper end
    assert f"Kc = {sug['gains']['Kc']!r}" in sug["toml"]
    rc_hi = sug["check"]["bounds"]["rho_c"]["bracket"][1]
    assert sug["gains"]["Kc"] >= 1 + 0.5 * rc_hi**2


@pytest.mark.parametrize(
    ("args", "code", "fragment"),
    [
        (["--radius", "inf"], 3, "unbounded"),
        (
            ["--suggest", "--margin", "1e300"],
            2,
            "'--margin': Input should be less than or equal to 10",
        ),
        (["--sigma-floor", "0"], 2, "'--sigma-floor': must be a finite number > 0 (got 0)"),
        (["--kn", "inf"], 2, "'--kn': must be a finite number > 0 (got inf)"),
    ],
)
def test_check_gains_hostile_flags(args, code, fragment):
    r = invoke("check-gains", "--effort", "0.02", *args)
    assert r.exit_code == code, r.stdout + r.stderr
    assert fragment in (r.stdout + r.stderr)
    assert "Traceback" not in r.stdout + r.stderr and "Warning" not in r.stderr


@pytest.mark.parametrize(
    ("text", "code", "fragment"),
    [
        # refused by the derived-Ko2 rules before the size limit: Ko1 <= alpha, Ko2 overflowing
        ("[gains]\nalpha = 1e300\n", 2, "alpha"),
        (
            "[gains]\nalpha = 1e300\nKo1 = 1e301\n",
            2,
            "derived Ko2 = alpha (Ko1 - alpha I) overflows",
        ),
        ("[gains]\nKo1 = 1e300\n", 2, "up to 1e100"),
        ("[gains]\nKc = 1e300\n", 2, "up to 1e100"),
        ("[model]\np2 = 0.5\n", 3, "NOT APPLICABLE"),
        ('[robot]\nname = "so101"\n', 3, "square J"),
    ],
)
def test_check_gains_hostile_configs(tmp_path, text, code, fragment):
    r = invoke("check-gains", str(_cfg(tmp_path, text)), "--effort", "0.02", "--samples", "50")
    assert r.exit_code == code, r.stdout + r.stderr
    assert fragment in (r.stdout + r.stderr)
    assert "Traceback" not in r.stdout + r.stderr and "Warning" not in r.stderr


def test_check_gains_bad_config_exit_2(tmp_path):
    cfg = _cfg(tmp_path, "[gains]\nKo1 = -3\n")
    r = invoke("check-gains", str(cfg))
    assert r.exit_code == 2
    assert "[gains -> Ko1] must be > 0 (got -3)" in r.stderr


def test_check_gains_bad_option():
    r = invoke("check-gains", "--radius", "-1")
    assert r.exit_code == 2 and "'--radius': must be > 0 (got -1)" in r.stderr


def test_compare_table_and_json(tmp_path):
    png = tmp_path / "cmp.png"
    r = runner.invoke(
        app,
        [
            "compare",
            "--observer",
            "kalman",
            "--observer",
            "dirty-derivative",
            "--duration",
            "1",
            "--counts",
            "4096",
            "--noise",
            "1e-4",
            "--plot",
            str(png),
        ],
        env={"COLUMNS": "250"},
    )
    assert r.exit_code == 0, r.output
    for text in (
        "model-free",
        "kalman",
        "dirty-derivative",
        "RMS |e|",
        "TV(tau)/s",
        "N m/s",
        "counts/rev 4096",
        "noise 0.0001 rad",
    ):
        assert text in r.stdout, text
    assert png.read_bytes()[:4] == b"\x89PNG"
    j = invoke(
        "compare",
        "--observer",
        "kalman",
        "--duration",
        "1",
        "--counts",
        "4096",
        "--noise",
        "1e-4",
        "--seeds",
        "2",
        "--json",
    )
    assert j.exit_code == 0
    data = json.loads(j.stdout)
    names = [o["observer"] for o in data["observers"]]
    assert names == ["model-free", "kalman"]
    k = data["observers"][1]
    assert k["seeds"] == 2 and k["rms_abs_e_transient_std"] > 0  # noisy runs differ by seed
    assert [r["seed"] for r in data["runs"]["kalman"]] == [0, 1]
    assert data["settings"]["kalman"]["measurement std from"].startswith("[sensing]")


def test_compare_reports_divergence_as_a_row(tmp_path):
    # Levant with L = 2 rad/s^2 is far below the transient's joint accelerations: it diverges
    cfg = _cfg(tmp_path, "[simulation]\nduration = 3\n[observers.levant]\nL = 2.0\n")
    r = invoke("compare", "--config", str(cfg), "--observer", "levant", "--json")
    assert r.exit_code == 0
    rows = {o["observer"]: o for o in json.loads(r.stdout)["observers"]}
    assert rows["model-free"]["diverged"] == []
    (d,) = rows["levant"]["diverged"]
    assert 0 < d["stop_time"] < 3 and d["stop_cause"]  # diverges (bound or singularity)


def test_compare_observer_refusing_the_scenario_is_a_row():
    r = runner.invoke(
        app,
        ["compare", "--observer", "high-gain", "--duration", "0.5", "--dt", "0.01"],
        env={"COLUMNS": "250"},
    )
    assert r.exit_code == 0
    assert "not run: [observer] high-gain: eps = 0.01 s is too small for dt = 0.01 s" in r.stdout


def test_compare_unknown_observer_suggests():
    r = invoke("compare", "--observer", "levnt")
    assert r.exit_code == 2 and "did you mean 'levant'?" in r.stderr


def test_compare_all_runs_every_observer():
    r = invoke("compare", "--all", "--duration", "0.2", "--json")
    assert r.exit_code == 0
    names = {o["observer"] for o in json.loads(r.stdout)["observers"]}
    from robotfb import registry

    assert names == set(registry.observers.names())


def test_check_gains_zero_mass_link_gives_a_verdict(tmp_path):
    """A URDF link of zero mass (issue 11: ZeroDivisionError): sampled bounds, a verdict that
    is never PASS, no traceback; a joint carrying only massless links is refused (exit 2)."""
    from pathlib import Path

    ex = Path(__file__).parent.parent / "examples"
    urdf = (ex / "planar2.urdf").read_text().replace('<mass value="1.2"/>', '<mass value="0"/>')
    (tmp_path / "zm.urdf").write_text(urdf)
    cfg = (ex / "planar2_urdf.toml").read_text().replace("planar2.urdf", "zm.urdf")
    (tmp_path / "zm.toml").write_text(cfg)
    r = invoke("check-gains", str(tmp_path / "zm.toml"), "--samples", "50")
    assert r.exit_code in (1, 3), r.stdout + r.stderr
    assert "Traceback" not in r.stdout + r.stderr and "never PASS" in r.stdout


@pytest.mark.parametrize("delay", [0.3, 2.5])
def test_ctrl_c_while_starting_or_simulating_exits_130_without_a_traceback(tmp_path, delay):
    """The console script: Ctrl-C during its imports, or in a long simulate, exits with 130 at
    once (robotfb.cli._interrupted), not with a KeyboardInterrupt traceback."""
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    exe = str(Path(sys.executable).with_name("robotfb"))
    p = subprocess.Popen(
        # 5e4 s: longer than any machine runs in the test's seconds (2000 s, once the driver is
        # cached, ended before the signal: exit 0, or -2 when it met the interpreter's shutdown)
        [exe, "simulate", "--duration", "50000"], cwd=tmp_path, stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE, text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )  # fmt: skip
    time.sleep(delay)
    p.send_signal(signal.SIGINT)
    err = p.communicate(timeout=60)[1]
    assert p.returncode == 130, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err
