"""Where a sweep run's time goes outside the compiled loop: the paper scenario (planar2, 10 s)
and UR5 (2 s), each a ``gains.Kc`` sweep run by :func:`robotfb.explore.sweep.run` in this
process on one thread (``run_rows(..., threads=1)`` with Ctrl-C ignored, as in a sweep's
worker process), so that every phase's time is this process's.

Run:  uv run python benchmarks/profile_sweep.py [--runs N] [--repeat R]

Each phase is timed by wrapping the function that does it (the real code path, nothing
re-implemented): making the run's configuration dict (``Plan.config``), parsing it
(``parse_config``), building the blocks (``build``), the size check, the trajectory grid
(``grid_key`` + ``reference_grid``), ``run_setup`` minus the compiled loop (assembling the
driver's arguments, the records, the result and its settings), the compiled loop itself,
the metrics and row (``runner._row``) and writing the rows
(``Store.write``). Every phase is this thread's CPU time (``time.thread_time``: a shared
machine's load does not inflate it), exclusive of the phases inside it; the compiled loop is
the CPU time of the driver's calls (the dispatch into them included); "other" is the sweep's
CPU time minus all of them (task dispatch, the tally).

Writes benchmarks/results/sweep_overhead.json.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "src"))

SCENARIOS = {
    "paper (planar2, 10 s)": {"simulation": {"duration": 10.0}},
    "ur5 (2 s)": {"robot": {"name": "ur5"}, "simulation": {"duration": 2.0}},
}

SPENT: dict[str, float] = defaultdict(float)
#: measure the code as it was before the per-run cuts (each turned off here, nothing else):
#: the driver called through numba's dispatcher, every robot built per run, a thread pool
#: for one thread, the URDF robots' parameter record extracted at every use, 32 runs per
#: run_many call on one thread
BEFORE = False
ONE_THREAD = 4  # runner.CHUNK_ONE_THREAD (set by main)
_STACK: list[list[float]] = []


def _wrap(owner: Any, name: str, label: str) -> None:
    """Time ``owner.name`` under ``label``, exclusive of the wrapped calls inside it."""
    fn = getattr(owner, name)

    def timed(*a: Any, **kw: Any) -> Any:
        _STACK.append([0.0])
        t0 = time.thread_time()
        try:
            return fn(*a, **kw)
        finally:
            dt = time.thread_time() - t0
            inner = _STACK.pop()[0]
            SPENT[label] += dt - inner
            if _STACK:
                _STACK[-1][0] += dt

    setattr(owner, name, timed)


def instrument() -> None:
    """Wrap the phases (module docstring)."""
    from robotfb import config
    from robotfb.explore import runner, store, sweep
    from robotfb.robots import tree_family
    from robotfb.robots.urdf import UrdfRobot
    from robotfb.sim import batch, build, engine

    _wrap(sweep.Plan, "config", "config dict (Plan.config)")
    _wrap(config, "parse_config", "parse + validate (parse_config)")
    _wrap(build, "build", "build blocks (build)")
    _wrap(engine, "check_size", "size check")
    _wrap(batch, "grid_key", "trajectory grid key")
    _wrap(engine, "reference_grid", "trajectory grid")
    _wrap(engine, "run_setup", "run_setup outside the loop")
    _wrap(runner, "_row", "metrics + row (runner._row)")
    _wrap(store.Store, "write", "write rows (Store.write)")
    entry = engine._entry

    def timed_entry(chunk: Any, head: Any, T: Any, k_end: int) -> Any:
        call = entry(chunk, head, T, k_end) if not BEFORE else chunk

        def timed(*args: Any) -> Any:
            _STACK.append([0.0])
            t0 = time.thread_time()
            try:
                return call(*args)
            finally:
                dt = time.thread_time() - t0
                _STACK.pop()
                SPENT["compiled loop (driver calls)"] += dt
                _STACK[-1][0] += dt
                if call is chunk and head is not None and not BEFORE:  # as run_setup does
                    engine._learn(chunk, head, args)

        return timed

    engine._entry = timed_entry
    robot = build.build_robot
    build.build_robot = lambda section, source=None, where="robot", cache=None: robot(
        section, source, where, None if BEFORE else cache
    )
    inline = batch._inline
    batch._inline = lambda workers: False if BEFORE else inline(workers)
    params = UrdfRobot.params
    UrdfRobot.params = property(lambda r: tree_family.params_of(r) if BEFORE else params.fget(r))
    # one thread, this process, Ctrl-C ignored as in a sweep's worker process: every phase
    # is measured here, on the path a worker takes
    runner.backend = lambda cluster, jobs: runner._Inline(1)
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def profile(base: dict[str, Any], runs: int, tmp: Path) -> dict[str, Any]:
    """Per-run microseconds of every phase of an ``runs``-run Kc sweep (after a warm-up)."""
    from robotfb.explore import runner, sweep

    runner.CHUNK_ONE_THREAD = runner.CHUNK if BEFORE else ONE_THREAD
    sweep.run(sweep.plan(base, ["gains.Kc=5:20:4"]), tmp / f"w{time.monotonic_ns()}.csv")
    SPENT.clear()
    p = sweep.plan(base, [f"gains.Kc=5:20:{runs}"])
    c0, t0 = time.process_time(), time.perf_counter()
    out = sweep.run(p, tmp / f"s{time.monotonic_ns()}.csv")
    cpu, wall = time.process_time() - c0, time.perf_counter() - t0
    assert out.finished and out.tally.counts["completed"] == runs
    phases = {k: v / runs * 1e6 for k, v in sorted(SPENT.items(), key=lambda kv: -kv[1])}
    loop = phases["compiled loop (driver calls)"]
    phases["other (dispatch, pool, tally)"] = cpu / runs * 1e6 - sum(phases.values())
    return {
        "runs": runs,
        "per run [us]": {k: round(v, 1) for k, v in phases.items()},
        "cpu per run [us]": round(cpu / runs * 1e6, 1),
        "wall per run [us]": round(wall / runs * 1e6, 1),
        "cpu / loop": round(cpu / runs * 1e6 / loop, 3),
    }


def main() -> None:
    global BEFORE, ONE_THREAD
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    from robotfb.explore import runner

    ONE_THREAD = runner.CHUNK_ONE_THREAD
    instrument()
    out: dict[str, Any] = {
        "what": "per-run CPU of a gains.Kc sweep on one thread, by phase, best of "
        f"{args.repeat} interleaved passes of {args.runs} runs; 'before': the per-run cuts "
        "turned off (BEFORE in benchmarks/profile_sweep.py), 'after': this code",
        "load average": round(os.getloadavg()[0], 2),
    }
    with tempfile.TemporaryDirectory() as d:
        for name, base in SCENARIOS.items():
            best: dict[str, dict[str, Any]] = {}
            for _ in range(args.repeat):
                for mode in ("after", "before"):
                    BEFORE = mode == "before"
                    r = profile(base, args.runs, Path(d))
                    if mode not in best or r["cpu per run [us]"] < best[mode]["cpu per run [us]"]:
                        best[mode] = r
            BEFORE = False
            loop = best["after"]["per run [us]"]["compiled loop (driver calls)"]
            cpu_b, cpu_a = best["before"]["cpu per run [us]"], best["after"]["cpu per run [us]"]
            out[name] = {
                **best,
                "loop (after's driver calls) [us]": loop,
                "before: cpu / loop": round(cpu_b / loop, 3),
                "after: cpu / loop": round(cpu_a / loop, 3),
                "runs per cpu second, after / before": round(cpu_b / cpu_a, 3),
            }
            print(f"{name}: CPU per run {cpu_b:.0f} -> {cpu_a:.0f} us ({cpu_b / cpu_a:.2f}x "
                  f"the runs per CPU second); loop {loop:.0f} us: {cpu_b / loop:.2f}x -> "
                  f"{cpu_a / loop:.2f}x the loop")  # fmt: skip
            for k, v in best["after"]["per run [us]"].items():
                was = best["before"]["per run [us]"].get(k, float("nan"))
                print(f"  {k:34s} {was:8.1f} -> {v:8.1f} us")
    out["load average after"] = round(os.getloadavg()[0], 2)
    path = ROOT / "benchmarks" / "results" / "sweep_overhead.json"
    path.write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
