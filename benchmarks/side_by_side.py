"""Before/after of the driver refactor, side by side in one run (issue 10).

Run:  uv run python benchmarks/side_by_side.py BASELINE_SRC [--rounds N]

``BASELINE_SRC`` is the ``src`` directory of a checkout of the baseline commit (e.g. ``git
worktree add --detach /tmp/base 42e1a8c`` then ``/tmp/base/src``). Every figure is measured in
fresh processes, alternating baseline and current code round by round so that both see the same
machine state; each is the best (and median) over the rounds. First compile: a fresh numba cache
directory per measurement, whole process of a 10 ms run (imports included), minus the same
process with the cache warm.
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

RUNS = {
    "planar2 paper 60 s": "{}",
    "ur5 pose 5 s": '{"robot": {"name": "ur5"}, "simulation": {"duration": 5}}',
    "panda pose 5 s": '{"robot": {"name": "panda"}, "simulation": {"duration": 5}}',
    "planar2 paper 60 s, noisy (12-bit, 2e-4)": (
        '{"sensing": {"counts_per_rev": 4096, "noise_std": 2e-4}}'
    ),
}
PLUGIN = {
    "planar2 60 s, model-free": '{"observer": {"name": "model-free"}}',
    "planar2 60 s, eso (plugin)": '{"observer": {"name": "eso"}}',
    "planar2 60 s, kalman": '{"observer": {"name": "kalman"}}',
}
TIMING = """
import json, sys, time
from robotfb import simulate
cfg = json.loads(sys.argv[1])
d = dict(cfg); d["simulation"] = {**cfg.get("simulation", {}), "duration": 0.2}
simulate(d)
w = [simulate(cfg).wall_time for _ in range(5)]
print(min(w))
"""
COMPILE = """
from robotfb import simulate
simulate({"robot": {"name": "%s"}, "simulation": {"duration": 0.01}})
"""


def run(src: str | None, code: str, *args: str, env: dict | None = None) -> str:
    e = dict(os.environ if env is None else env)
    if src:
        e["PYTHONPATH"] = src
    out = subprocess.run([sys.executable, "-c", code, *args], env=e, check=True,
                         capture_output=True, text=True)  # fmt: skip
    return out.stdout.strip()


def process_seconds(src: str | None, code: str, env: dict) -> float:
    t0 = time.perf_counter()
    run(src, code, env=env)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("baseline_src")
    ap.add_argument("--rounds", type=int, default=3)
    a = ap.parse_args()
    res: dict[str, dict[str, list[float]]] = {}
    for robot in ("planar2", "ur5"):
        for label, src in (("before", a.baseline_src), ("after", None)):
            with tempfile.TemporaryDirectory() as cache:
                env = {**os.environ, "NUMBA_CACHE_DIR": cache}
                cold = process_seconds(src, COMPILE % robot, env)
                warm = min(process_seconds(src, COMPILE % robot, env) for _ in range(2))
            key = f"first compile, {robot} (s, cold - warm process)"
            res.setdefault(key, {})[label] = [cold - warm]
            print(key, label, f"{cold - warm:.1f}", flush=True)
    for _ in range(a.rounds):
        for name, cfg in RUNS.items():
            for label, src in (("before", a.baseline_src), ("after", None)):
                res.setdefault(name, {}).setdefault(label, []).append(float(run(src, TIMING, cfg)))
        for name, cfg in PLUGIN.items():
            res.setdefault(name, {}).setdefault("after", []).append(float(run(None, TIMING, cfg)))
    print(f"{'figure':<48} {'before':>12} {'after':>12} {'after/before':>12}")
    for name, d in res.items():
        b, f = d.get("before"), d.get("after")
        bs = f"{min(b):.4f}" if b else "-"
        fs = f"{min(f):.4f}"
        ratio = f"{min(f) / min(b):.2f}" if b else "-"
        print(f"{name:<48} {bs:>12} {fs:>12} {ratio:>12}")
    meds = {k: {lab: statistics.median(v) for lab, v in d.items()} for k, d in res.items()}
    print(json.dumps({"best": {k: {lab: min(v) for lab, v in d.items()} for k, d in res.items()},
                      "median": meds}, indent=1))  # fmt: skip


if __name__ == "__main__":
    main()
