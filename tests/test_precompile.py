"""The helper process that compiles some of a new driver's kernels alongside
(robotfb.sim.precompile): its kernels and signatures are the ones the driver compiles, it
changes no result, and it starts only when the warm-up is slow."""

from __future__ import annotations

import json
import os
import pickle
import subprocess
import sys
from collections import namedtuple
from pathlib import Path

import numpy as np

from robotfb import simulate
from robotfb.robots import tree as T
from robotfb.sim import precompile

CFG = {"robot": {"name": "planar2"}, "simulation": {"duration": 0.5}}

# A fresh numba cache (so the driver is compiled), the helper forced on (also on one CPU) and
# waited for before the driver compiles: then every kernel it was given must be found in the
# cache by the driver's compilation (a cache hit, no miss): the helper compiled exactly the
# signatures the driver needs (a drift between precompile.jobs and the driver, or a helper that
# compiles nothing, shows here).
SCRIPT = r"""
import importlib, json
from robotfb.sim import precompile
precompile.enabled = lambda: True
seen = []
orig = precompile.jobs
def record(*a):
    js = orig(*a)
    seen.extend(js)
    return js
precompile.jobs = record
class Waited(precompile.Helper):
    def __enter__(self):
        self._start()
        if self._proc is not None:
            self._proc.wait()
        return self
precompile.Helper = Waited
from robotfb import simulate
res = simulate(json.loads(CFG))
report = []
for module, qualname, sig in precompile._signatures(seen):
    d = importlib.import_module(module)
    for part in qualname.split("."):
        d = getattr(d, part)
    st = d.stats
    report.append([qualname, sig in d.signatures, st.cache_hits.get(sig, 0),
                   st.cache_misses.get(sig, 0)])
print(json.dumps({"helped": res.settings.get("fast path compile"), "jobs": report,
                  "e": res.e.tolist(), "tau": res.tau.tolist()}))
"""


def test_helper_compiles_the_drivers_kernels_and_changes_nothing(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    script = SCRIPT.replace("json.loads(CFG)", f"json.loads({json.dumps(json.dumps(CFG))})")
    out = subprocess.run(
        [sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0, out.stderr[-2000:]
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got["helped"] and "helper process" in got["helped"]
    assert len(got["jobs"]) >= 6
    for name, compiled, hits, misses in got["jobs"]:
        # never compiled here; loaded, or not needed (inside a kernel loaded from the cache)
        assert misses == 0 and (not compiled or hits >= 1), name
    # what the driver calls itself, loaded from the helper's entries (the controller's torque
    # with the model's kernels it calls inside its own entry)
    loaded = {name for name, compiled, hits, misses in got["jobs"] if compiled}
    assert {"base", "paper_torque", "step", "accel"} <= loaded, loaded
    ref = simulate(CFG)  # this process: cached driver, no helper
    np.testing.assert_array_equal(np.array(got["e"]), ref.e)
    np.testing.assert_array_equal(np.array(got["tau"]), ref.tau)


def _helper(payload: dict, cache: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    return subprocess.run(
        [sys.executable, "-P", "-m", "robotfb.sim.precompile"], input=pickle.dumps(payload),
        env=env, capture_output=True, timeout=120,
    )  # fmt: skip


def test_helper_compiles_nothing_from_sources_edited_since(tmp_path):
    """The helper compares the sources' digests with the parent's: one file differs (an edit
    saved during the parent's compile), nothing is compiled; the same digests, it compiles."""
    from numba import types

    from robotfb import kernel_sources

    tree_py = str(Path(T.__file__).resolve())
    digest = kernel_sources.digest(Path(tree_py))
    job = ("robotfb.robots.tree", "trig", (types.float64[::1], types.float64[:, ::1]))
    stale = _helper({"sources": {tree_py: "0" * 40}, "jobs": [job]}, tmp_path / "a")
    assert stale.returncode == 0 and not list((tmp_path / "a").rglob("tree.trig-*.nbi"))
    fresh = _helper({"sources": {tree_py: digest}, "jobs": [job]}, tmp_path / "b")
    assert fresh.returncode == 0 and list((tmp_path / "b").rglob("tree.trig-*.nbi"))


def test_a_record_pickle_cannot_send_means_no_helper(monkeypatch):
    """A record made in a function (pickle cannot name its class), or jobs that cannot be
    described: no payload, and starting is a no-op (this process compiles everything)."""
    monkeypatch.setattr(precompile, "enabled", lambda: True)
    Local = namedtuple("Local", "a")
    ok = precompile.Helper([(T.trig, (np.zeros(2), np.zeros((2, 2))))])
    assert ok._payload is not None  # the positive control
    for js in ([(T.trig, (Local(np.zeros(2)), np.zeros((2, 2))))], _broken_jobs):
        h = precompile.Helper(js)
        assert h._payload is None
        h._start()
        assert not h.started
        h.stop()


def _broken_jobs():
    raise AttributeError("a block without the kernel the jobs name")


def test_no_helper_from_a_frozen_or_embedding_executable(monkeypatch):
    monkeypatch.setattr(sys, "executable", "/usr/bin/uwsgi")
    assert not precompile._interpreter()
    monkeypatch.setattr(sys, "executable", "")
    assert not precompile._interpreter()
    monkeypatch.setattr(sys, "executable", "/opt/venv/bin/python3.11")
    monkeypatch.setattr(sys, "frozen", True, raising=False)
    assert not precompile._interpreter()


def test_no_helper_when_the_driver_is_cached_or_turned_off(monkeypatch):
    h = precompile.Helper([])
    with h:  # returns at once, as a cached driver does
        pass
    assert not h.started
    monkeypatch.setenv("ROBOTFB_PRECOMPILE", "0")
    assert not precompile.enabled()
    off = precompile.Helper([(T.trig, (np.zeros(2), np.zeros((2, 2))))])
    assert off._payload is None  # nothing evaluated or pickled
    off._start()
    assert not off.started
    monkeypatch.setenv("ROBOTFB_PRECOMPILE", "1")
    assert precompile.enabled() == (len(os.sched_getaffinity(0)) > 1)


def _enabled_in_worker(_):
    return precompile.enabled()


def test_no_helper_in_a_pool_worker(monkeypatch):
    import concurrent.futures as cf
    import multiprocessing as mp

    monkeypatch.setenv("ROBOTFB_PRECOMPILE", "1")
    with cf.ProcessPoolExecutor(1, mp_context=mp.get_context("spawn")) as ex:
        assert ex.submit(_enabled_in_worker, 0).result(timeout=120) is False


def test_a_helper_that_cannot_compile_its_jobs_is_harmless(tmp_path):
    """Unknown modules, wrong signatures, an unreadable payload: the helper exits 0."""
    from numba import types

    jobs = [("robotfb.no_such_module", "f", ()), ("robotfb.robots.tree", "trig", (types.int64,))]
    out = _helper({"sources": {}, "jobs": jobs}, tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    bad = subprocess.run(
        [sys.executable, "-P", "-m", "robotfb.sim.precompile"], input=b"not a pickle",
        env=env, capture_output=True, timeout=120,
    )  # fmt: skip
    assert bad.returncode == 0, bad.stderr[-2000:]
