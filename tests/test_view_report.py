"""`robotfb report` of a run, a sweep and a comparison: one page with the headline metrics,
settings, inline figures; bad sources are one line, exit 2."""

import json

import pytest
from typer.testing import CliRunner

from robotfb import simulate
from robotfb.cli import app
from robotfb.view.report import kind, report, varied_keys

runner = CliRunner()


@pytest.fixture(scope="module")
def npz(tmp_path_factory):
    p = tmp_path_factory.mktemp("rep") / "run.npz"
    simulate({"simulation": {"duration": 0.5}, "gains": {"Kc": 12.0}}).save(p)
    return p


def test_run_page(npz, tmp_path):
    out, size, what = report(npz, tmp_path / "r.html", view=False)
    page = out.read_text()
    assert what == "run" and size == len(page.encode())
    assert page.count("<svg") == 1 and "Headline metrics" in page
    assert "controller gain Kc [1/s] (gains.Kc)" in page  # differs from the paper's 10
    assert "[gains]" in page and "Kc = 12.0" in page  # the full configuration
    assert "3-D view" not in page
    with_view = report(npz, tmp_path / "v.html")[0].read_text()
    assert 'iframe class="robotfb-view"' in with_view


def test_sweep_page(tmp_path):
    head = "run,sweep,gains.Kc,sensing.seed,status,message,rms_abs_e_tail,max_abs_tau\n"
    rows = "".join(f"{i},s,{kc},0,completed,,{1e-3 * kc},{kc}\n" for i, kc in enumerate([5, 10]))
    src = tmp_path / "s.csv"
    src.write_text(head + rows + "2,s,20.0,0,stopped,diverged,,\n")
    out, _, what = report(src, tmp_path / "s.html")
    page = out.read_text()
    assert what == "sweep" and page.count("<svg") == 2  # RMS |e| and max |tau|
    assert "3 runs (2 completed, 1 stopped, 0 refused)" in page
    assert "controller gain Kc [1/s]" in page
    assert varied_keys([{"a.b": 1, "c.d": 1, "status": "x"}, {"a.b": 2, "c.d": 1}]) == ["a.b"]


def test_compare_page(tmp_path):
    obs = [
        {"observer": n, "seeds": 1, "diverged": [], "error": None,
         **{k: v for k in ("rms_abs_e_transient", "rms_abs_e_rest", "final_abs_e",
                           "max_velocity_error", "rms_velocity_error", "max_abs_tau", "rms_tau",
                           "tau_tv_per_s", "wall_time") for k, v in [(k, x), (k + "_std", 0.0)]}}
        for n, x in (("model-free", 0.5), ("kalman", 0.25))
    ]  # fmt: skip
    doc = {"observers": obs, "settings": {"kalman": {"q": 1.0}}, "runs": {}, "sensing": {"seed": 0}}
    src = tmp_path / "c.json"
    src.write_text(json.dumps(doc))
    page = report(src, tmp_path / "c.html")[0].read_text()
    assert page.count("<svg") == 1 and "Observer kalman" in page and "noise seed" in page


def test_report_command_and_bad_sources(npz, tmp_path):
    out = tmp_path / "r.html"
    r = runner.invoke(app, ["report", str(npz), "-o", str(out), "--no-view"])
    assert r.exit_code == 0, r.output
    assert f"wrote {out}" in r.stdout and "the report of a run" in r.stdout
    (tmp_path / "x.json").write_text("[1, 2]")
    (tmp_path / "x.txt").write_text("hello")
    (tmp_path / "x.csv").write_text("a,b\n1,2\n")
    for src, said in [
        (tmp_path / "none.npz", "no such file"),
        (tmp_path / "x.json", "not a compare --json document"),
        (tmp_path / "x.txt", "a report is made of"),
        (tmp_path / "x.csv", "not a sweep"),
    ]:
        r = runner.invoke(app, ["report", str(src), "-o", str(out)])
        assert r.exit_code == 2 and said in r.stderr and "Traceback" not in r.output, r.output
    r = runner.invoke(app, ["report", str(npz), "-o", str(tmp_path / "r.pdf")])
    assert r.exit_code == 2 and "--out" in r.stderr
    assert kind(npz) == "run"
