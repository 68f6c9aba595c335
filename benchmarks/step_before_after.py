"""Per-step CPU time of the whole closed loop, this tree against a baseline tree, side by side.

Run:  uv run python benchmarks/step_before_after.py BASELINE_SRC [--robot NAME ...] [--rounds N]

``BASELINE_SRC`` is the ``src`` directory of a checkout of the baseline commit (``git archive
COMMIT src | tar -x -C /tmp/base``). Each round runs one process per tree and robot, the two
trees alternating, each with a numba cache directory of its own (compiled once, before the
timed rounds). In a process: the thread CPU time (``time.thread_time``: on a shared machine wall
time mostly measures the other processes) of ``simulate`` with the default settings for
``--long`` and for ``--short`` s of simulated time, best of ``--reps`` each; the per-step figure
is their difference over the samples between (the set-up cancels). Reported: best and median
over the rounds, the ratio of the bests and of the medians, and the load average before and
after. Writes ``benchmarks/results/step_before_after.json`` (``--out`` another file).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
OUT = HERE / "results" / "step_before_after.json"
CODE = """
import json, sys, time
from robotfb import simulate
robot, short, long_, reps = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4])
def cpu(d):
    t0 = time.thread_time()
    simulate({"robot": {"name": robot}, "simulation": {"duration": d}})
    return time.thread_time() - t0
cpu(short)
a = min(cpu(short) for _ in range(reps))
b = min(cpu(long_) for _ in range(reps))
dt = 1e-3
print(json.dumps((b - a) / ((long_ - short) / dt) * 1e6))
"""


def _one(src: str | None, cache: str, robot: str, a: argparse.Namespace) -> float:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    if src:
        env["PYTHONPATH"] = src
    args = [robot, str(a.short), str(a.long), str(a.reps)]
    p = subprocess.run([sys.executable, "-c", CODE, *args], env=env, capture_output=True,
                       text=True, check=True)  # fmt: skip
    return float(p.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("baseline_src")
    ap.add_argument("--robot", action="append", default=None)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--short", type=float, default=2.0)
    ap.add_argument("--long", type=float, default=12.0)
    ap.add_argument("--out", type=Path, default=OUT)
    a = ap.parse_args()
    robots = a.robot or ["panda", "xarm7", "ur5"]
    trees = {"baseline": a.baseline_src, "this tree": str(HERE.parent / "src")}
    caches = {k: tempfile.mkdtemp(prefix="robotfb-ab-") for k in trees}
    load0 = os.getloadavg()[0]
    for robot in robots:  # compile both, untimed
        for k, src in trees.items():
            _one(src, caches[k], robot, argparse.Namespace(short=0.01, long=0.02, reps=1))
    us: dict[str, dict[str, list[float]]] = {r: {k: [] for k in trees} for r in robots}
    for _ in range(a.rounds):
        for robot in robots:
            for k, src in trees.items():
                us[robot][k].append(_one(src, caches[k], robot, a))
    rows = []
    for robot in robots:
        b, t = us[robot]["baseline"], us[robot]["this tree"]
        rows.append({
            "robot": robot,
            "baseline us/step (best, median)": [round(min(b), 3), round(statistics.median(b), 3)],
            "this tree us/step (best, median)": [round(min(t), 3), round(statistics.median(t), 3)],
            "ratio of bests": round(min(t) / min(b), 3),
            "ratio of medians": round(statistics.median(t) / statistics.median(b), 3),
            "samples": {"baseline": [round(x, 3) for x in b],
                        "this tree": [round(x, 3) for x in t]},
        })  # fmt: skip
    res = {"baseline": a.baseline_src, "rounds": a.rounds, "load_1min": [load0, os.getloadavg()[0]],
           "rows": rows}  # fmt: skip
    a.out.parent.mkdir(exist_ok=True)
    a.out.write_text(json.dumps(res, indent=1) + "\n")
    for r in rows:
        print(r["robot"], r["baseline us/step (best, median)"],
              r["this tree us/step (best, median)"], r["ratio of bests"],
              r["ratio of medians"])  # fmt: skip
    print("load", res["load_1min"])


if __name__ == "__main__":
    main()
