"""The cost of one plant step of each engine, for the up-front time estimate of
:func:`robotfb.sim.engine.check_size` (issue 25: it assumed 20 ns per compiled step).

Run:  uv run python benchmarks/step_cost.py [--out benchmarks/step_cost.json]

For each engine (compiled driver, reference Python loop) and robot (planar2: 2 joints, closed
form; ur5 and panda: 6 and 7 joints, the URDF tree family), a run of the paper's controller is
timed by the CPU time of the process around the loop (``time.process_time`` around the run
minus the build, best of 3: on a shared machine wall time mostly measures the other processes)
and divided by its plant steps ((samples + 1) x substeps). The
estimate divides these by a safety factor (a faster machine) and scales them with the joint
count n as the measured growth between 2 and 7 joints.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

from robotfb import simulate
from robotfb.sim.build import as_setup

RUNS = {  # robot -> (engine -> simulated seconds), sized for about a second of loop each
    "planar2": {"fast": 20.0, "reference": 0.5},
    "ur5": {"fast": 5.0, "reference": 0.2},
    "panda": {"fast": 5.0, "reference": 0.2},
}


def measure(robot: str, engine: str, duration: float) -> dict:
    cfg = {"robot": {"name": robot}, "simulation": {"duration": duration, "engine": engine}}
    setup = as_setup(cfg)
    sim = setup.config.simulation
    steps = (sim.n_steps + 1) * sim.substeps
    from robotfb.sim.simulate import run

    simulate(cfg)  # compile or load the driver
    times = []
    for _ in range(3):
        s = as_setup(cfg)
        t0 = time.process_time()
        run(s)
        times.append(time.process_time() - t0)
    best = min(times)
    return {
        "robot": robot,
        "joints": setup.n,
        "engine": engine,
        "plant steps": steps,
        "substeps": sim.substeps,
        "best loop CPU time [s]": best,
        "per plant step [ns]": best / steps * 1e9,
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", type=Path, default=Path(__file__).with_name("step_cost.json"))
    args = ap.parse_args()
    rows = [measure(r, e, d) for r, by in RUNS.items() for e, d in by.items()]
    for row in rows:
        print(f"{row['robot']:8s} n={row['joints']} {row['engine']:9s} "
              f"{row['per plant step [ns]']:12.0f} ns per plant step")  # fmt: skip
    out = {"machine": platform.processor() or platform.machine(), "rows": rows}
    args.out.write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
