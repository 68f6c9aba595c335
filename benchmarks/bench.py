"""Performance figures of robotfb, each next to its target and a plain-numpy baseline.

Run:  uv run python benchmarks/bench.py [--quick]

Prints one line per figure. Timings are medians of repeated runs on this machine, after a
warm-up; the compile cost of the compiled loop is measured separately in fresh processes (an
empty numba cache, then the cache that run wrote).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
import timeit
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def median_time(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def process_time(args: list[str], repeat: int = 3, env: dict | None = None) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(args, check=True, capture_output=True, env=env)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def line(name: str, value: str, target: str, note: str = "") -> dict:
    print(f"{name:<52} {value:>16}   target {target:<14} {note}")
    return {"figure": name, "value": value, "target": target, "note": note}


def pinocchio_step_cost(name: str) -> float:
    """Seconds of the Pinocchio calls one control step of the default loop makes."""
    import pinocchio as pin

    from robotfb import registry

    r = registry.robots.load(name)()
    q, v, tau = r.default_q0(), np.full(r.n, 0.1), np.ones(r.n)
    m, d, fid = r.model, r.data, r.fid
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def calls():
        for _ in range(4):  # RK4
            pin.aba(m, d, q, v, tau)
        pin.computeFrameJacobian(m, d, q, fid, lwa)
        pin.crba(m, d, q)
        pin.computeCoriolisMatrix(m, d, q, v)
        pin.computeGeneralizedGravity(m, d, q)
        pin.computeJointJacobiansTimeVariation(m, d, q, v)
        pin.getFrameJacobianTimeVariation(m, d, fid, lwa)

    n = 5000
    return timeit.timeit(calls, number=n) / n


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="fewer repetitions")
    args = ap.parse_args()
    rep = 3 if args.quick else 7
    from robotfb import simulate
    from robotfb.sim.batch import simulate_batch

    out = []
    print(f"robotfb benchmarks on {os.cpu_count()} cores, Python {sys.version.split()[0]}")
    # -- compile cost, in fresh processes ---------------------------------------------------
    for label, robot in (("planar2", "planar2"), ("URDF (tree)", "ur5")):
        with tempfile.TemporaryDirectory() as cache:
            env = {**os.environ, "NUMBA_CACHE_DIR": cache}
            cfg = {"robot": {"name": robot}, "simulation": {"duration": 0.01}}
            code = (
                f"from robotfb import simulate; r = simulate({cfg!r}); "
                "print(r.settings['fast path compile/load in this process [s]'])"
            )
            cmd = [sys.executable, "-c", code]
            cold, warm = (
                float(subprocess.run(cmd, env=env, check=True, capture_output=True,
                                     text=True).stdout.strip())
                for _ in range(2)
            )  # fmt: skip
        out.append(line(f"{label} loop: first compile (empty cache)", f"{cold:.2f} s", "reported"))
        out.append(line(f"{label} loop: load from cache, new process", f"{warm:.2f} s", "cached"))
    # -- planar2 paper scenario -------------------------------------------------------------
    # The machine's speed drifts in stretches (see README), and noise only ever adds time: each
    # figure is printed as best of N (timeit's convention) with the median next to it. The
    # compiled runs are spread before and after the baseline runs so that both see the same
    # stretches of machine state.
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from plain_numpy import plain_loop

    simulate()  # warm-up
    calls, loops, plains, refs = [], [], [], []
    for _ in range(max(2, rep // 2)):
        for _ in range(5):
            t0 = time.perf_counter()
            res = simulate()
            calls.append(time.perf_counter() - t0)
            loops.append(res.wall_time)
        plains.append(plain_loop(60.0)[1])
        refs.append(simulate({"simulation": {"engine": "reference"}}).wall_time)
    for _ in range(5):
        loops.append(simulate().wall_time)
    best, med = min(loops), statistics.median(loops)
    out.append(
        line(
            "planar2 paper 60 s at 1 kHz, compiled loop",
            f"{best * 1e3:.1f} ms",
            "<= 30 ms",
            f"best of {len(loops)} = {60 / best:.0f}x real time; median {med * 1e3:.1f} ms; "
            f"whole call best {min(calls) * 1e3:.1f} ms, median "
            f"{statistics.median(calls) * 1e3:.1f} ms",
        )
    )
    pb, pm = min(plains), statistics.median(plains)
    out.append(
        line(
            "planar2 paper 60 s, straightforward numpy loop",
            f"{pb:.2f} s",
            "",
            f"best of {len(plains)}, {pb / 60000 * 1e6:.0f} us per step; median {pm:.2f} s "
            "(benchmarks/plain_numpy.py)",
        )
    )
    out.append(
        line(
            "  speed-up of the compiled loop over it",
            f"{pb / best:.0f}x",
            ">= 300x",
            f"best over best; median over median {pm / med:.0f}x",
        )
    )
    rb, rm = min(refs), statistics.median(refs)
    out.append(
        line(
            "planar2 paper 60 s, robotfb reference loop (numpy)",
            f"{rb:.2f} s",
            "",
            f"{60 / rb:.1f}x real time; compiled loop {rb / best:.0f}x faster "
            f"(medians: {rm / med:.0f}x)",
        )
    )
    # -- batch --------------------------------------------------------------------------------
    cfgs = [{"gains": {"Kc": 8.0 + 0.04 * i}} for i in range(100)]
    batch = median_time(lambda: simulate_batch(cfgs), max(2, rep // 2))
    out.append(
        line(
            "batch: 100 planar2 paper runs, both cores",
            f"{batch:.2f} s",
            "<= 2 s",
            f"{batch / 100 * 1e3:.1f} ms per run",
        )
    )
    # -- URDF arms ----------------------------------------------------------------------------
    for name in ("ur5", "panda"):
        T = 5.0
        simulate({"robot": {"name": name}, "simulation": {"duration": 0.5}})  # warm-up
        walls = [
            simulate({"robot": {"name": name}, "simulation": {"duration": T}}).wall_time
            for _ in range(rep)
        ]
        wall = statistics.median(walls)
        r = simulate(
            {"robot": {"name": name}, "simulation": {"duration": 1.0, "engine": "reference"}}
        )
        step, ref_step = wall / (T / 1e-3), r.wall_time / 1000
        pc = pinocchio_step_cost(name)
        out.append(
            line(
                f"{name} pose task at 1 kHz, compiled loop",
                f"{T / wall:.0f}x rt",
                ">= 50x rt",
                f"step {step * 1e6:.1f} us; Pinocchio calls a step needs {pc * 1e6:.1f} us",
            )
        )
        out.append(
            line(
                f"{name} pose task at 1 kHz, reference loop (Pinocchio)",
                f"{1e-3 / ref_step:.1f}x rt",
                "",
                f"step {ref_step * 1e6:.0f} us; compiled loop {ref_step / step:.0f}x faster",
            )
        )
    # -- CLI ----------------------------------------------------------------------------------
    exe = str(Path(sys.executable).parent / "robotfb")
    process_time([exe, "--help"], 1)
    helpt = process_time([exe, "--help"], rep)
    out.append(line("robotfb --help (whole process)", f"{helpt:.2f} s", "<= 0.3 s"))
    process_time([exe, "simulate", "--robot", "planar2"], 1)
    simt = process_time([exe, "simulate", "--robot", "planar2"], rep)
    out.append(
        line(
            "robotfb simulate --robot planar2 (whole process)",
            f"{simt:.2f} s",
            "<= 1.5 s",
            "warm numba cache",
        )
    )
    (ROOT / "benchmarks" / "results.json").write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
