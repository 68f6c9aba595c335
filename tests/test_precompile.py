"""The helper process that compiles some of a new driver's kernels alongside
(robotfb.sim.precompile): its kernels and signatures are the ones the driver compiles, it
changes no result, and it starts only when the warm-up is slow."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np

from robotfb import simulate
from robotfb.sim import precompile

CFG = {"robot": {"name": "planar2"}, "simulation": {"duration": 0.5}}

# A fresh numba cache (so the driver is compiled): the helper starts at once, and afterwards
# every kernel it was given must be one of the compiled signatures of that kernel (a drift
# between precompile.jobs and the driver would show here).
SCRIPT = r"""
import importlib, json
from robotfb.sim import precompile
precompile.AFTER = 0.0
seen = []
orig = precompile.jobs
def record(*a):
    js = orig(*a)
    seen.extend(js)
    return js
precompile.jobs = record
from robotfb import simulate
res = simulate(json.loads(CFG))
missing = []
sigs = precompile._signatures(seen)
for module, qualname, sig in sigs:
    d = importlib.import_module(module)
    for part in qualname.split("."):
        d = getattr(d, part)
    if sig not in d.signatures:
        missing.append(qualname)
print(json.dumps({"helped": res.settings.get("fast path compile"), "jobs": len(sigs),
                  "missing": missing, "e": res.e.tolist(), "tau": res.tau.tolist()}))
"""


def test_helper_compiles_the_drivers_kernels_and_changes_nothing(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path), ROBOTFB_PRECOMPILE="1")
    script = SCRIPT.replace("json.loads(CFG)", f"json.loads({json.dumps(json.dumps(CFG))})")
    out = subprocess.run(
        [sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0, out.stderr[-2000:]
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got["helped"] and "helper process" in got["helped"]
    assert got["jobs"] >= 6 and got["missing"] == []
    ref = simulate(CFG)  # this process: cached driver, no helper
    np.testing.assert_array_equal(np.array(got["e"]), ref.e)
    np.testing.assert_array_equal(np.array(got["tau"]), ref.tau)
    assert any(tmp_path.rglob("*.nbi"))


def test_no_helper_when_the_driver_is_cached_or_turned_off(monkeypatch):
    h = precompile.Helper([])
    with h:  # returns at once, as a cached driver does
        pass
    assert not h.started
    monkeypatch.setenv("ROBOTFB_PRECOMPILE", "0")
    assert not precompile.enabled()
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
    """Unknown modules and wrong signatures: the helper skips them and exits 0."""
    import pickle

    from numba import types

    payload = pickle.dumps(
        [("robotfb.no_such_module", "f", ()), ("robotfb.robots.tree", "trig", (types.int64,))]
    )
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    out = subprocess.run(
        [sys.executable, "-m", "robotfb.sim.precompile"], input=payload, env=env,
        capture_output=True, timeout=120,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr[-2000:]
