"""robotfb tune: Optuna studies that persist, failed trials, Pareto fronts, the check-gains
constraint, the [gains] table."""

import json
import math
import tomllib

import pytest
from typer.testing import CliRunner

from robotfb.cli import app
from robotfb.explore import theorem, tune

cli = CliRunner()


def invoke(*args):
    return cli.invoke(app, list(args))


def test_second_call_continues_the_study(tmp_path):
    db = f"sqlite:///{tmp_path / 's.db'}"
    args = ["tune", "--vary", "gains.Kc=2:50:log", "--vary", "gains.Ko1=10:200:log",
            "--duration", "3", "--transient", "1.5", "--storage", db, "--json"]  # fmt: skip
    r1 = invoke(*args, "--trials", "6")
    assert r1.exit_code == 0, r1.output
    d1 = json.loads(r1.stdout)
    assert (d1["trials"], d1["new"], d1["completed"]) == (6, 6, 6)
    r2 = invoke(*args, "--trials", "4")
    assert r2.exit_code == 0, r2.output
    d2 = json.loads(r2.stdout)
    assert (d2["trials"], d2["new"]) == (10, 4)
    assert d2["best"][0]["values"][0] <= d1["best"][0]["values"][0]
    # the [gains] table is valid TOML with the best trial's gains
    g = tomllib.loads(d2["gains_toml"])["gains"]
    best = d2["best"][0]["params"]
    assert g["Kc"] == pytest.approx(best["gains.Kc"], rel=1e-5)
    assert g["Ko1"] == pytest.approx(best["gains.Ko1"], rel=1e-5)
    assert g["alpha"] == 1 and g["Ko3"] == 5
    # the best value is that configuration's metric, run again
    from robotfb import simulate
    from robotfb.analysis.metrics import compute_metrics

    res = simulate({"simulation": {"duration": 3.0}, "gains": {"Kc": best["gains.Kc"],
                    "Ko1": best["gains.Ko1"]}})  # fmt: skip
    assert compute_metrics(res, transient=1.5)["rms_abs_e_rest"] == d2["best"][0]["values"][0]
    # other objectives on the same study: refused
    r3 = invoke(*args, "--trials", "1", "--objective", "peak-torque")
    assert r3.exit_code == 2 and "give the same ones" in r3.output


def test_stopped_runs_are_failed_trials_and_text_output(tmp_path):
    db = f"sqlite:///{tmp_path / 's.db'}"
    r = invoke("tune", "--vary", "simulation.dt=0.001:0.1:log", "--trials", "12", "--duration",
               "2", "--transient", "1", "--storage", db, "--study", "dt")  # fmt: skip
    assert r.exit_code == 0, r.output
    import optuna

    st = optuna.load_study(study_name="dt", storage=db)
    failed = [t for t in st.trials if t.state == optuna.trial.TrialState.FAIL]
    done = [t for t in st.trials if t.state == optuna.trial.TrialState.COMPLETE]
    assert failed and done
    assert all(t.user_attrs["status"] == "stopped" and t.user_attrs["message"] for t in failed)
    assert max(t.params["simulation.dt"] for t in done) < min(
        t.params["simulation.dt"] for t in failed
    )
    assert f"{len(failed)} failed" in r.stdout and "[gains]" in r.stdout
    assert "[simulation]\ndt = " in r.stdout


def test_two_objectives_give_a_pareto_front(tmp_path):
    db = f"sqlite:///{tmp_path / 's.db'}"
    png = tmp_path / "p.png"
    r = invoke("tune", "--vary", "gains.Kc=2:50:log", "--vary", "gains.Ko1=10:200:log",
               "--trials", "16", "--duration", "3", "--transient", "1.5",
               "--objective", "tracking", "--objective", "torque-variation",
               "--storage", db, "--json", "--plot", str(png))  # fmt: skip
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert d["objectives"] == ["rms_abs_e_rest", "tau_tv_per_s"]
    front = [b["values"] for b in d["best"]]
    assert len(front) >= 2
    for a in front:  # no point of the front dominates another
        assert not any(b != a and b[0] <= a[0] and b[1] <= a[1] for b in front)
    # along the front, better tracking costs more torque
    assert [v[0] for v in front] == sorted(v[0] for v in front)
    assert [v[1] for v in front] == sorted((v[1] for v in front), reverse=True)
    assert png.stat().st_size > 5000


def test_check_gains_constraint_follows_the_verdict(tmp_path):
    db = f"sqlite:///{tmp_path / 's.db'}"
    data = {
        "initial": {"observer_init": "at-rest"},
        "gains": {"Ko1": 772400.0, "Ko3": [0.03632, 0.02522], "Kc": 117.4},
        "simulation": {"dt": 1e-6, "duration": 0.01, "record_every": 100},
    }
    res = tune.tune(data, ["gains.Kc=100:140"], trials=2, objectives=["final_abs_e"],
                    storage=db, require_check_gains=True, check_samples=100, check_effort=0.1,
                    batch=2)  # fmt: skip
    from robotfb.config import parse_config
    from robotfb.sim.build import build

    feasible = {t.number for t in res.feasible()}
    for t in res.study.trials:
        cfg = res.config_of(t)
        verdict = theorem.theorem(build(parse_config(cfg)), samples=100, effort=0.1).verdict
        assert (t.number in feasible) == (verdict is True)
        assert t.user_attrs["constraint"] == [0.0 if verdict is True else 1.0]
    assert all(t in res.feasible() for t in res.best())


def test_verdicts_of_the_typed_check():
    """Each of the check's four verdicts maps to True / False / None (never a pass when the
    check cannot decide); R is read from its bracket, inf as None."""

    from robotfb.theorem.verdict import Bracket, GainCheck

    def check(verdict, R=None):
        bounds = {} if R is None else {"R": Bracket(*R, "test")}
        return GainCheck(verdict, [], "test", {}, bounds=bounds)

    assert theorem.of_check(check("pass", (4.0, 4.5))) == theorem.Theorem(True, 4.0, "pass", 4.5)
    assert theorem.of_check(check("fail")).verdict is False
    assert theorem.of_check(check("fail")).label == "fails"
    for undecided in ("inconclusive", "not applicable"):
        th = theorem.of_check(check(undecided, (4.0, math.inf)))
        assert th.verdict is None and th.label == undecided
        assert (th.radius, th.radius_hi) == (4.0, None)
    assert theorem.of_check(check("pass")).radius is None
    with pytest.raises(ValueError, match="unknown check-gains verdict"):
        theorem.of_check(check("holds"))


def test_every_verdict_the_check_gives_is_mapped():
    """The verdict words written in the theorem package are exactly the mapped four."""
    import re
    from pathlib import Path

    import robotfb.theorem

    words = set()
    for path in Path(robotfb.theorem.__file__).parent.glob("*.py"):
        text = path.read_text()
        words |= set(re.findall(r'GainCheck\(\s*"([a-z ]+)"', text))
        words |= set(re.findall(r'verdict = "([a-z ]+)"', text))
    assert words and words <= set(theorem.VERDICTS)


def test_bad_flags(tmp_path):
    db = f"sqlite:///{tmp_path / 's.db'}"
    for args, msg in [
        (["--vary", "gains.Kc=1:2:3"], "no count"),
        (["--vary", "gains.Kc=1:2", "--objective", "speed"], "--objective 'speed' is not"),
        (["--vary", "gains.Kc=1:2", "--duration", "5"], "--transient 10 s must be below"),
        (["--vary", "gains.Kc=-1:2"], "[gains -> Kc] must be > 0"),
        ([], "at least one key"),
    ]:
        r = invoke("tune", *args, "--storage", db, "--trials", "1")
        assert r.exit_code == 2, (args, r.output)
        assert msg in r.output and "Traceback" not in r.output


def test_stock_urdf_arm(tmp_path):
    db = f"sqlite:///{tmp_path / 's.db'}"
    r = invoke("tune", "--robot", "ur5", "--vary", "gains.Ko1=10:100:log", "--trials", "3",
               "--duration", "0.4", "--transient", "0.2", "--storage", db, "--json")  # fmt: skip
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert d["completed"] == 3
    g = tomllib.loads(d["gains_toml"])["gains"]
    assert len(g["Kc"]) == 6  # ur5's per-joint Kc of the stock defaults


def test_bad_storage_is_one_line(tmp_path):
    r = invoke("tune", "--vary", "gains.Kc=1:2", "--duration", "0.2", "--transient", "0.1",
               "--trials", "1", "--storage", f"sqlite:///{tmp_path}/no/such/dir/s.db")  # fmt: skip
    assert r.exit_code == 2 and "--storage" in r.output
    assert len(r.output.strip().splitlines()) == 1


def test_front_table_rows_span_the_whole_front():
    from robotfb.cli.tune import _spread

    rows = _spread(list(range(30)), 20)
    assert len(rows) == 20 and rows[0] == 0 and rows[-1] == 29  # both ends, not the first 10
    assert _spread([1, 2, 3], 20) == [1, 2, 3]
