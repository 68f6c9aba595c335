"""Speed of each registered controller on the compiled driver, per sample (one controller step
plus the observer, the plant's substeps and the bookkeeping: the whole loop's cost per sample,
which is what a user waits for), relative to the paper's controller.

usage: uv run python benchmarks/controller_speed.py [--duration 10] [--repeat 3] [--out FILE]

Each (robot, controller) run is repeated ``--repeat`` times interleaved (round-robin) after a
warm-up run that compiles or loads the driver, and the fastest wall time is kept (a loaded
machine only slows runs down). Writes JSON (default benchmarks/results/controller_speed.json),
with the machine's load averages before and after.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

import robotfb
from robotfb import registry

ROBOTS = {"planar2": {}, "ur5": {"robot": {"name": "ur5"}}, "panda": {"robot": {"name": "panda"}}}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out", default="benchmarks/results/controller_speed.json")
    a = ap.parse_args()
    ctls = registry.controllers.names()
    res: dict[str, dict[str, float]] = {}
    load0 = os.getloadavg()
    for robot, base in ROBOTS.items():
        cfgs = {c: {**base, "controller": {"name": c}, "simulation": {"duration": a.duration}}
                for c in ctls}  # fmt: skip
        best = {c: float("inf") for c in ctls}
        for c in ctls:
            robotfb.simulate({**cfgs[c], "simulation": {"duration": 0.01}})  # warm-up
        for _ in range(a.repeat):
            for c in ctls:
                r = robotfb.simulate(cfgs[c])
                best[c] = min(best[c], r.wall_time / max(int(r.k_recorded[-1]), 1))
        res[robot] = {c: best[c] * 1e9 for c in ctls}
        p = res[robot]["paper"]
        for c in ctls:
            print(f"{robot:8s} {c:16s} {res[robot][c]:8.0f} ns/sample  x{res[robot][c] / p:.2f}")
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    doc = {"ns_per_sample": res, "duration_s": a.duration,
           "load before, after": [load0, os.getloadavg()]}  # fmt: skip
    Path(a.out).write_text(json.dumps(doc, indent=1))
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
