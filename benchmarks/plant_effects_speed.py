"""Speed of the default path before/after the plant effects (issue 22), and the cost of an
effect when it is on.

Run:  uv run python benchmarks/plant_effects_speed.py BASELINE_SRC [--rounds N] [--out F]

``BASELINE_SRC`` is the ``src`` directory of the baseline (e.g. ``git archive main | tar -x
-C /tmp/base`` then ``/tmp/base/src``). Each figure is the CPU time (``time.thread_time``) the
compiled driver's chunks take in one run, the best of :data:`REPEATS` warm runs in a fresh
process, the two trees alternating round by round; CPU time rather than wall time, because on a
loaded machine the wall time mostly measures the wait for a core. The JSON holds the best and
the median over the rounds.
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

from side_by_side import run

#: warm runs per process
REPEATS = 20
#: the CPU time of the driver's chunks in a run: best of REPEATS warm runs (seconds)
TIMING = """
import json, sys, time
from robotfb import simulate
from robotfb.sim import driver
cfg = json.loads(sys.argv[1])
d = dict(cfg); d["simulation"] = {**cfg.get("simulation", {}), "duration": 0.2}
simulate(d)
orig = driver.run_chunk
spent = [0.0]
def timed(*a):
    t = time.thread_time()
    try:
        return orig(*a)
    finally:
        spent[0] += time.thread_time() - t
driver.run_chunk = timed
best = float("inf")
for _ in range(REPEATS):
    spent[0] = 0.0
    simulate(cfg)
    best = min(best, spent[0])
print(best)
""".replace("REPEATS", str(REPEATS))

RUNS = {
    "planar2 paper 60 s": "{}",
    "ur5 pose 5 s": '{"robot": {"name": "ur5"}, "simulation": {"duration": 5}}',
}
EFFECTS = {
    "planar2 paper 60 s, Coulomb 1 N m": '{"plant": {"coulomb": 1.0}}',
    "planar2 paper 60 s, Coulomb + stops + rotor": (
        '{"plant": {"coulomb": 1.0, "rotor_inertia": 0.01, "joint_limits": true, '
        '"limit_lower": [-3, -3], "limit_upper": [3, 3]}}'
    ),
    "planar2 paper 60 s, actuator lag 1 ms": '{"plant": {"torque_time_constant": 0.001}}',
    "ur5 pose 5 s, Coulomb 1 N m": (
        '{"robot": {"name": "ur5"}, "simulation": {"duration": 5}, "plant": {"coulomb": 1.0}}'
    ),
}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("baseline_src")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--out", default=str(Path(__file__).with_name("results_plant_effects.json")))
    a = ap.parse_args()
    res: dict[str, dict[str, list[float]]] = {}
    for _ in range(a.rounds):
        for name, cfg in RUNS.items():
            for label, src in (("before", a.baseline_src), ("after", None)):
                res.setdefault(name, {}).setdefault(label, []).append(float(run(src, TIMING, cfg)))
        for name, cfg in EFFECTS.items():
            res.setdefault(name, {}).setdefault("after", []).append(float(run(None, TIMING, cfg)))
    print(f"{'figure (driver CPU time, s)':<48} {'before':>10} {'after':>10} {'ratio':>8}")
    for name, d in res.items():
        b, f = d.get("before"), d["after"]
        ratio = f"{min(f) / min(b):.3f}" if b else "-"
        bs = f"{min(b):.4f}" if b else "-"
        print(f"{name:<48} {bs:>10} {min(f):>10.4f} {ratio:>8}")
    out = {
        "best": {k: {lab: min(v) for lab, v in d.items()} for k, d in res.items()},
        "median": {k: {lab: statistics.median(v) for lab, v in d.items()} for k, d in res.items()},
        "rounds": a.rounds,
    }
    Path(a.out).write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
