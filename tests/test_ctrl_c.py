"""Ctrl-C of the commands keeps what is done and writes what was asked for, then exits 130
(issue 25): the SIGINT is real (sent by the process to itself from inside the run's loop)."""

from __future__ import annotations

import os
import signal

import matplotlib.image
import numpy as np
import pytest
from typer.testing import CliRunner

from robotfb.cli import app

runner = CliRunner()


def test_simulate_ctrl_c_saves_and_draws_the_run_so_far(tmp_path, monkeypatch):
    """SIGINT in the third chunk: the series up to it is saved (.npz read back) and drawn (a
    PNG matplotlib reads), the stop is said with its time, exit 130."""
    from robotfb.sim import driver

    real, calls = driver.run_chunk, []

    def chunk(*args):
        if args[-1] > 0:  # (not the warm-up call, which runs no sample)
            calls.append(1)
        out = real(*args)
        if len(calls) == 3:  # as if it came during the compiled chunk: handled on its return
            os.kill(os.getpid(), signal.SIGINT)
        return out

    monkeypatch.setattr(driver, "run_chunk", chunk)
    monkeypatch.setattr(driver, "chunk_rows", lambda rate, left: min(left, 500))
    npz, png = tmp_path / "r.npz", tmp_path / "r.png"
    r = runner.invoke(app, ["simulate", "--duration", "5", "--save", str(npz), "--plot",
                            str(png), "--dpi", "30"])  # fmt: skip
    assert r.exit_code == 130, r.output
    assert "interrupted at t = 1.499 s by Ctrl-C" in r.stderr
    assert str(npz) in r.stderr and "Traceback" not in r.output
    with np.load(npz) as z:  # the three chunks of 500 samples, complete
        assert z["t"].size == 1500 and z["t"][-1] == pytest.approx(1.499)
    img = matplotlib.image.imread(png)
    assert img.ndim == 3 and img.shape[1] > 100
    assert len(calls) == 3  # no chunk ran after the signal


def test_simulate_ctrl_c_while_preparing_runs_nothing(tmp_path, monkeypatch):
    """A Ctrl-C before the loop (while building or compiling): exit 130, nothing written."""
    import robotfb.sim.simulate as sim

    def build_interrupted(*a, **k):
        os.kill(os.getpid(), signal.SIGINT)
        raise AssertionError("the signal did not stop the run")  # pragma: no cover

    monkeypatch.setattr(sim, "run", build_interrupted)
    npz = tmp_path / "r.npz"
    r = runner.invoke(app, ["simulate", "--duration", "5", "--save", str(npz)])
    assert r.exit_code == 130, r.output
    assert "interrupted while preparing: nothing was run" in r.stderr
    assert not npz.exists()


def test_warmup_ctrl_c_ends_its_workers_and_exits_130(tmp_path, monkeypatch):
    """SIGINT as the first combination is submitted: the workers are ended (not waited for
    while they compile), the stop is said, exit 130."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    import robotfb.cli.warmup as wu

    class Pool(ProcessPoolExecutor):
        def submit(self, *a, **k):
            fut = super().submit(*a, **k)
            os.kill(os.getpid(), signal.SIGINT)
            return fut

    monkeypatch.setattr(wu, "ProcessPoolExecutor", Pool)
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "cache"))  # nothing cached: compiles
    r = runner.invoke(app, ["warmup", "--robot", "planar2", "--observer", "exact", "-j", "1"])
    assert r.exit_code == 130, r.output
    assert "interrupted after" in r.stderr and "0 of 1 combinations are in the cache" in r.stderr
    assert mp.active_children() == []  # the worker is gone


def test_tune_json_ctrl_c_keeps_the_trials_told_and_exits_130(tmp_path, monkeypatch):
    """--json too: the trials run before the Ctrl-C are in the study and in the JSON; the
    stop is said on stderr and the exit code is 130 (it was 0)."""
    import json

    from robotfb.explore import runner as rn

    real = rn.run_rows

    def rows_then_sigint(*a, **k):
        out = real(*a, **k)
        os.kill(os.getpid(), signal.SIGINT)  # a flag: the trials of this batch are told
        return out

    monkeypatch.setattr(rn, "run_rows", rows_then_sigint)
    db = tmp_path / "s.db"
    r = runner.invoke(app, ["tune", "--vary", "gains.Kc=5:50", "--trials", "50", "--duration",
                            "0.2", "--transient", "0.1", "--storage", f"sqlite:///{db}",
                            "--json"])  # fmt: skip
    assert r.exit_code == 130, r.output
    doc = json.loads(r.stdout)
    assert 0 < doc["new"] < 50 and doc["trials"] == doc["new"]
    assert f"interrupted after {doc['new']} of 50 trials" in r.stderr


def test_compare_stops_within_a_group_and_leaves_out_the_seeds_cut_short(monkeypatch):
    """Ctrl-C while a group of 8 seeds runs: the runs under way end at their next chunk (the
    group is not run to its end); the seeds they were running are not in the row, the seeds
    finished before are (their metrics equal those of an uninterrupted comparison)."""
    from robotfb.analysis.compare import compare
    from robotfb.config import parse_config
    from robotfb.sim import driver

    monkeypatch.setattr(driver, "chunk_rows", lambda rate, left: min(left, 500))
    cfg = parse_config({"simulation": {"duration": 5.0}, "sensing": {"noise_std": 1e-4}})
    calls = [0]

    def count():
        calls[0] += 1
        return False

    compare(cfg, [], seeds=1, stop=count)
    per_run = calls[0] - 2  # polls of one run (one per chunk); 2 by compare itself
    # Ctrl-C in the second group, once its first run (in this thread) has finished and the
    # 7 others (on the pool's threads) have run a few chunks each, none all of its chunks
    at, calls[0] = 2 + 8 * per_run + 1 + per_run + per_run - 2, 0

    def stop():
        calls[0] += 1
        return calls[0] > at

    rows = compare(cfg, [], seeds=16, stop=stop)
    (row,) = rows
    seeds = [r["seed"] for r in row.runs]
    assert seeds == list(range(cfg.sensing.seed, cfg.sensing.seed + 9)), seeds
    assert calls[0] < 2 + 16 * per_run  # the 7 runs under way stopped, not run to their end
    full = compare(cfg, [], seeds=9)[0]
    assert [r["rms_abs_e_tail"] for r in row.runs] == [r["rms_abs_e_tail"] for r in full.runs]
