"""Throughput of `robotfb sweep`: 1000 and 10^4 runs of the 10 s paper scenario, locally and
on a Dask LocalCluster, against the ideal of 1000 x the single-run loop time / cores.

Run:  uv run python benchmarks/bench_sweep.py [--quick]

* single-run loop time: the compiled loop's own wall time (``SimResult.wall_time``) of one 10 s
  paper run at dt = 1 ms, best of 50 after a warm-up (noise only adds time; the median is
  printed too);
* the CPU seconds a sweep uses (this process and its worker processes) over 1000 loop times:
  the overhead factor the sweep would have on two idle cores, less sensitive to the load of a
  shared machine than the wall time;
* the sweeps vary gains.Kc over 5..20 (every run completes) and write a CSV, timed end to end
  from the call (worker start-up included) and, separately, without the first task's start-up
  (the rate of the rest);
* per-run throughput: the runs per second of the 1000-run sweep on the worker processes
  over the runs per second of the single-run loop (1 / its best loop time), both measured in
  this one run; per core from CPU time (1000 loop times / the sweep's CPU seconds);
* the cluster: a LocalCluster of one single-threaded worker process per core, started (and
  warmed by a small sweep) before the timed 1000 runs; overhead = its time / the local
  processes' time - 1.

Writes benchmarks/results_sweep.json.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "src"))

from robotfb.explore import sweep  # noqa: E402

BASE = {"simulation": {"duration": 10.0}}
CPU: list[float] = []
REPEAT = 3
#: the throughput row's numbers (also written to benchmarks/results/sweep_throughput.json)
THROUGHPUT: dict[str, float] = {}


def loop_time(repeat: int = 50) -> tuple[float, float, float]:
    """Best and median loop time, and median whole run() call, of one 10 s paper run, s."""
    from robotfb.config import parse_config
    from robotfb.sim.build import build
    from robotfb.sim.simulate import run

    cfg = parse_config(BASE)
    run(build(cfg))
    loops, calls = [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = run(build(cfg))
        calls.append(time.perf_counter() - t0)
        loops.append(res.wall_time)
    return min(loops), statistics.median(loops), statistics.median(calls)


def cpu() -> float:
    """CPU seconds of this process and its finished children."""
    a, b = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return a.ru_utime + a.ru_stime + b.ru_utime + b.ru_stime


def timed_sweep(n: int, tmp: Path, **kw) -> tuple[float, float]:
    """(end-to-end seconds, seconds after the first finished task) of an n-run Kc sweep;
    the CPU seconds it used (local processes are reaped at its end) go to ``CPU[-1]``."""
    p = sweep.plan(BASE, [f"gains.Kc=5:20:{n}"])
    out = tmp / f"s{n}_{time.monotonic_ns()}.csv"
    first: list[float] = []

    def progress(done: int, total: int) -> None:
        if done and not first:
            first.append(time.perf_counter())
            first.append(done)

    t0, c0 = time.perf_counter(), cpu()
    res = sweep.run(p, out, progress=progress, **kw)
    t1 = time.perf_counter()
    CPU.append(cpu() - c0)
    assert res.finished and len(res.rows) == n
    assert all(r["status"] == "completed" for r in res.rows)
    rest = (t1 - first[0]) * n / max(n - first[1], 1) if first else t1 - t0
    return t1 - t0, rest


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="skip the 10^4 runs")
    args = ap.parse_args()
    cores = os.cpu_count() or 1
    load = os.getloadavg()[0]
    loop, loop_med, call = loop_time()
    ideal = 1000 * loop / cores
    rows = []

    def add(fig: str, value: str, target: str, note: str = "") -> None:
        rows.append({"figure": fig, "value": value, "target": target, "note": note})
        print(f"{fig}: {value}  (target {target}) {note}", flush=True)

    add("single 10 s paper run: compiled loop", f"{loop * 1e3:.2f} ms best of 50",
        "reported", f"median {loop_med * 1e3:.2f} ms; whole run() call {call * 1e3:.2f} ms; "
        f"load average {load:.2f}")  # fmt: skip
    add(f"ideal for 1000 runs (1000 x loop / {cores} cores)", f"{ideal:.2f} s", "reference")
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        from distributed import Client, LocalCluster

        # interleaved repeats, best of each (noise on a shared machine only adds time); the
        # cluster is started after the local runs of a repeat and closed before the next, so
        # that the local pool never forks a process that holds a Dask client's threads
        res: dict[str, list[tuple[float, float, float]]] = {"proc": [], "thread": [], "dask": []}
        starts, warms = [], []
        for _ in range(REPEAT):
            for key, kw in (("proc", {"jobs": cores}), ("thread", {"jobs": 1})):
                total, rest = timed_sweep(1000, tmp, **kw)
                res[key].append((total, rest, CPU[-1]))
            t0 = time.perf_counter()
            with (
                LocalCluster(n_workers=cores, threads_per_worker=1, dashboard_address=None) as lc,
                Client(lc) as client,
            ):
                starts.append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                timed_sweep(2 * cores, tmp, cluster=client)  # loads numba's cache on the workers
                warms.append(time.perf_counter() - t0)
                total, rest = timed_sweep(1000, tmp, cluster=client)
                res["dask"].append((total, rest, CPU[-1]))
        start, warm = min(starts), min(warms)
        for key, label in (("proc", f"{cores} worker processes"), ("thread", "this process")):
            total, rest, c = min(res[key])
            add(f"1000 runs, {label}", f"{total:.2f} s ({total / ideal:.2f}x ideal)",
                "<= 1.5x ideal + start-up",
                f"best of {REPEAT}; without the first task's start-up {rest:.2f} s "
                f"({rest / ideal:.2f}x); CPU {c:.2f} s = {c / (1000 * loop):.2f}x 1000 loops",
            )  # fmt: skip
        # runs per second of the sweep on every core over those of the single-run loop, from
        # the measurements above (one run of this script): wall time, and CPU per run (per core)
        total, _, c = min(res["proc"])
        med = statistics.median(t for t, _, _ in res["proc"])
        ratio, ratio_med = loop * 1000 / total, loop_med * 1000 / med
        per_core = 1000 * loop / c
        THROUGHPUT.update(
            cores=cores, loop_best_s=loop, loop_median_s=loop_med, sweep_best_s=total,
            sweep_median_s=med, sweep_cpu_s=c, ratio=ratio, ratio_median=ratio_med,
            per_core_cpu=per_core, load_start=load, load_end=os.getloadavg()[0],
        )  # fmt: skip
        add("per-run throughput vs the single-run loop",
            f"{ratio:.2f}x on {cores} cores ({ratio / cores:.2f}x per core)",
            ">= 1.5x",
            f"runs/s of the 1000-run sweep on {cores} worker processes, best of {REPEAT} "
            f"({1000 / total:.0f}; median {1000 / med:.0f}: {ratio_med:.2f}x against the "
            f"loop's median) over the single loop's runs/s (1 / best of 50: {1 / loop:.0f}); "
            f"per core from CPU time: 1000 loops / the sweep's CPU = {per_core:.2f}x; load "
            f"average {load:.2f} -> {os.getloadavg()[0]:.2f}",
        )  # fmt: skip
        local, dask = min(res["proc"])[0], min(res["dask"])[0]
        add("1000 runs, Dask LocalCluster (warm workers)",
            f"{dask:.2f} s ({dask / local - 1:+.0%} vs local processes)",
            "overhead < 15%",
            f"best of {REPEAT}; cluster start {start:.1f} s, first tasks (cache load) "
            f"{warm:.1f} s")  # fmt: skip
        if not args.quick:
            total, rest = timed_sweep(10_000, tmp, jobs=cores)
            add("10^4 runs, worker processes", f"{total:.1f} s", "< 60 s",
                f"{total / 10:.2f} s per 1000 runs; after start-up {rest:.1f} s; load average "
                f"{os.getloadavg()[0]:.2f}")  # fmt: skip
    out = ROOT / "benchmarks" / "results_sweep.json"
    out.write_text(json.dumps(rows, indent=2) + "\n")
    detail = ROOT / "benchmarks" / "results" / "sweep_throughput.json"
    detail.write_text(json.dumps(THROUGHPUT, indent=2) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
