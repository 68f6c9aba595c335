"""``robotfb warmup`` (robotfb.cli.warmup) through Typer's CliRunner: it compiles into the
cache it is given, in worker processes, and a later run of the same combination loads its
code from there instead of compiling it."""

from __future__ import annotations

import re

from typer.testing import CliRunner

from robotfb.cli import app
from robotfb.cli.warmup import plan

runner = CliRunner()


def test_warmup_compiles_then_the_next_run_loads(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "cache"))  # read by the workers
    args = ["warmup", "--robot", "planar2", "--observer", "exact", "--jobs", "1"]
    first = runner.invoke(app, args)
    assert first.exit_code == 0, first.output
    assert f"into {tmp_path / 'cache'}" in first.output
    m = re.search(r"\[1/1\] planar2 \+ exact: compiled (\d+) functions", first.output)
    assert m and int(m.group(1)) >= 10, first.output  # the family, the observer, the driver
    assert any((tmp_path / "cache").rglob("driver.run_chunk-*.nbc"))
    second = runner.invoke(app, args)  # a new worker process: everything from the cache
    assert second.exit_code == 0, second.output
    assert "[1/1] planar2 + exact: loaded from the cache" in second.output


def test_an_unknown_observer_is_refused_before_any_worker_starts(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "cache"))
    r = runner.invoke(app, ["warmup", "--observer", "no-such-observer"])
    assert r.exit_code == 2
    assert "no-such-observer" in r.output and "Traceback" not in r.output
    assert "warming" not in r.output  # no worker started


def test_the_plan_compiles_each_family_first_then_the_other_combinations():
    assert plan(["planar2", "ur5"], ["a", "b", "c"]) == [
        [("planar2", "a"), ("ur5", "a")],
        [("planar2", "b"), ("planar2", "c"), ("ur5", "b"), ("ur5", "c")],
    ]
    assert plan(["planar2"], ["a"]) == [[("planar2", "a")]]
