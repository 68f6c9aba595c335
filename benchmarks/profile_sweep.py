"""Where a sweep run's time goes outside the compiled loop: the paper scenario (planar2, 10 s)
and UR5 (2 s), each a ``gains.Kc`` sweep run by :func:`robotfb.explore.sweep.run` in one
process on one thread (Ctrl-C ignored, as in a sweep's worker process, which runs its tasks
with ``run_rows(..., threads=1)``), so that every phase's time is that process's.

Run:  uv run python benchmarks/profile_sweep.py [--runs N] [--repeat R] [--before SRC]

``--before SRC``: also measure another copy of robotfb's sources (e.g. the code before the
per-run cuts: ``git archive BASE src | tar -x -C /tmp/before`` with BASE the commit to compare
with, and ``--before /tmp/before/src``), in passes interleaved with this code's, each pass a
fresh process (its first runs load the numba cache and are not measured); the best pass of
each is kept (noise on a shared machine only adds time).

Each phase is timed by wrapping the function that does it (the real code path, nothing
re-implemented): making the run's configuration dict (``Plan.config``), parsing it
(``parse_config``), building the blocks (``build``), the size check, the trajectory grid
(``grid_key`` + ``reference_grid``), ``run_setup`` minus the compiled loop (assembling the
driver's arguments, the records, the result and its settings), the compiled loop itself,
the metrics and row (``runner._row``) and writing the rows (``Store.write``). Every phase is
the thread's CPU time (``time.thread_time``: a shared machine's load does not inflate it),
exclusive of the phases inside it; the compiled loop is the CPU time of the driver's calls
(numba's dispatch into them included: "before: cpu / after's loop" compares the code before
with the loop without it); "other" is the process's CPU time minus all of them
(task dispatch, run_many's bookkeeping, the tally).

Writes benchmarks/results/sweep_overhead.json.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = {
    "paper (planar2, 10 s)": {"simulation": {"duration": 10.0}},
    "ur5 (2 s)": {"robot": {"name": "ur5"}, "simulation": {"duration": 2.0}},
}
LOOP = "compiled loop (driver calls)"
SPENT: dict[str, float] = defaultdict(float)
_STACK: list[list[float]] = [[0.0]]


def _timed(fn: Any, label: str) -> Any:
    """``fn`` timed under ``label``, exclusive of the timed calls inside it."""

    def timed(*a: Any, **kw: Any) -> Any:
        _STACK.append([0.0])
        t0 = time.thread_time()
        try:
            return fn(*a, **kw)
        finally:
            dt = time.thread_time() - t0
            SPENT[label] += dt - _STACK.pop()[0]
            _STACK[-1][0] += dt

    return timed


def _wrap(owner: Any, name: str, label: str) -> None:
    setattr(owner, name, _timed(getattr(owner, name), label))


def instrument() -> None:
    """Wrap the phases (module docstring) of the robotfb on ``sys.path``."""
    from robotfb import config
    from robotfb.explore import runner, store, sweep
    from robotfb.sim import batch, build, driver, engine

    _wrap(sweep.Plan, "config", "config dict (Plan.config)")
    _wrap(config, "parse_config", "parse + validate (parse_config)")
    _wrap(build, "build", "build blocks (build)")
    _wrap(engine, "check_size", "size check")
    _wrap(batch, "grid_key", "trajectory grid key")
    _wrap(engine, "reference_grid", "trajectory grid")
    _wrap(engine, "run_setup", "run_setup outside the loop")
    _wrap(runner, "_row", "metrics + row (runner._row)")
    _wrap(store.Store, "write", "write rows (Store.write)")
    if hasattr(engine, "_entry"):  # the driver called through its entry point once known
        entry = engine._entry

        def timed_entry(chunk: Any, head: Any, T: Any, k_end: int) -> Any:
            call = entry(chunk, head, T, k_end)
            timed = _timed(call, LOOP)
            if call is not chunk:
                return timed

            def learning(*args: Any) -> Any:  # as run_setup does after a dispatcher call
                out = timed(*args)
                if head is not None:
                    engine._learn(chunk, head, args)
                return out

            return learning

        engine._entry = timed_entry
    else:  # the code before: run_setup calls driver.run_chunk, numba's dispatcher
        driver.run_chunk = _timed(driver.run_chunk, LOOP)
    # this process on one thread, Ctrl-C ignored: the path of a sweep's worker process
    runner.backend = lambda cluster, jobs: runner._Inline(1)
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def profile(base: dict[str, Any], runs: int, tmp: Path) -> dict[str, Any]:
    """Per-run CPU microseconds of every phase of a ``runs``-run Kc sweep (after a warm-up)."""
    from robotfb.explore import sweep

    sweep.run(sweep.plan(base, ["gains.Kc=5:20:8"]), tmp / f"w{time.monotonic_ns()}.csv")
    SPENT.clear()
    p = sweep.plan(base, [f"gains.Kc=5:20:{runs}"])
    c0, t0 = time.process_time(), time.perf_counter()
    out = sweep.run(p, tmp / f"s{time.monotonic_ns()}.csv")
    cpu, wall = time.process_time() - c0, time.perf_counter() - t0
    assert out.finished and out.tally.counts["completed"] == runs
    phases = {k: v / runs * 1e6 for k, v in sorted(SPENT.items(), key=lambda kv: -kv[1])}
    phases["other (dispatch, bookkeeping, tally)"] = cpu / runs * 1e6 - sum(phases.values())
    return {
        "per run [us]": {k: round(v, 1) for k, v in phases.items()},
        "cpu per run [us]": round(cpu / runs * 1e6, 1),
        "wall per run [us]": round(wall / runs * 1e6, 1),
        "cpu / loop": round(cpu / runs * 1e6 / phases[LOOP], 3),
    }


def one_pass(runs: int) -> dict[str, Any]:
    """Every scenario once in this process."""
    instrument()
    with tempfile.TemporaryDirectory() as d:
        return {name: profile(base, runs, Path(d)) for name, base in SCENARIOS.items()}


def run_pass(src: Path, runs: int) -> dict[str, Any]:
    """:func:`one_pass` in a fresh process importing robotfb from ``src``."""
    env = {**os.environ, "PYTHONPATH": str(src)}
    cmd = [sys.executable, __file__, "--one-pass", "--runs", str(runs)]
    out = subprocess.run(cmd, env=env, check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--before", type=Path, help="another robotfb src directory to compare")
    ap.add_argument("--one-pass", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one_pass:
        print(json.dumps(one_pass(args.runs)))
        return
    sources = {"after": ROOT / "src"}
    if args.before is not None:
        sources["before"] = args.before.resolve()
    out: dict[str, Any] = {
        "what": f"per-run CPU of a gains.Kc sweep of {args.runs} runs on one thread, by phase; "
        f"best of {args.repeat} interleaved passes, each a fresh process",
        "sources": {k: str(v) for k, v in sources.items()},
        "load average": round(os.getloadavg()[0], 2),
    }
    best: dict[str, dict[str, Any]] = {}
    for _ in range(args.repeat):
        for mode, src in sources.items():
            for name, r in run_pass(src, args.runs).items():
                b = best.setdefault(name, {})
                if mode not in b or r["cpu per run [us]"] < b[mode]["cpu per run [us]"]:
                    b[mode] = r
    out["load average after"] = round(os.getloadavg()[0], 2)
    for name, b in best.items():
        out[name] = b
        a = b["after"]
        print(f"{name}: CPU per run {a['cpu per run [us]']:.0f} us = {a['cpu / loop']:.2f}x "
              f"its loop ({a['per run [us]'][LOOP]:.0f} us)")  # fmt: skip
        if "before" in b:
            w = b["before"]
            gain = w["cpu per run [us]"] / a["cpu per run [us]"]
            b["runs per CPU second, after / before"] = round(gain, 3)
            # against one loop time, the compiled loop without numba's typing (after's)
            b["before: cpu / after's loop"] = round(
                w["cpu per run [us]"] / a["per run [us]"][LOOP], 3
            )
            was_loop = w["per run [us]"][LOOP]
            print(f"  before: {w['cpu per run [us]']:.0f} us = {w['cpu / loop']:.2f}x its loop "
                  f"({was_loop:.0f} us); runs per CPU second x{gain:.2f}")  # fmt: skip
        for k, v in a["per run [us]"].items():
            was = b.get("before", {}).get("per run [us]", {}).get(k, float("nan"))
            print(f"  {k:38s} {was:8.1f} -> {v:8.1f} us")
    path = ROOT / "benchmarks" / "results" / "sweep_overhead.json"
    path.write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
