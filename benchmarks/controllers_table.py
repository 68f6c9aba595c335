"""The controllers table of docs/controllers.md: every registered controller x {model-free,
kalman, exact} on planar2 (the paper scenario, ideal and with a 12-bit encoder plus noise), UR5
and Panda (their default 10 s circles): RMS |e| after the first 10 s, max |tau_i|, torque
variation per second (robotfb.analysis.metrics), through ``robotfb.compare(...,
controllers=...)``: the same path as ``robotfb compare --controller A --controller B
--observer kalman --observer exact``.

usage: uv run python benchmarks/controllers_table.py [--duration 20] [--out FILE.json]
Prints Markdown (pasted into docs/controllers.md) and writes JSON (default
benchmarks/results/controllers_table.json).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import robotfb
from robotfb import registry

OBSERVERS = ["kalman", "exact"]  # with the model-free baseline first
SCENARIOS = {
    "planar2, paper scenario": {},
    "planar2, 12-bit encoder + noise 1e-4 rad": {
        "sensing": {"counts_per_rev": 4096, "noise_std": 1e-4, "seed": 0}
    },
    "UR5": {"robot": {"name": "ur5"}},
    "Panda": {"robot": {"name": "panda"}},
}


def fmt(v: float, spec: str) -> str:
    return "-" if v is None or not math.isfinite(v) else format(v, spec)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--out", default="benchmarks/results/controllers_table.json")
    a = ap.parse_args()
    ctls = registry.controllers.names()
    out: dict[str, list[dict[str, object]]] = {}
    lines = []
    for title, cfg in SCENARIOS.items():
        cfg = {**cfg, "simulation": {"duration": a.duration}}
        rows = robotfb.compare(cfg, OBSERVERS, controllers=ctls)
        sums = [r.summary() for r in rows]
        out[title] = sums
        lines += [f"**{title}** ({a.duration:g} s)", ""]
        lines += ["| controller | observer | RMS \\|e\\| after 10 s [m] | max \\|tau_i\\| [N m] "
                  "| TV(tau)/s [N m/s] | status |", "|---|---|---:|---:|---:|---|"]  # fmt: skip
        for s in sums:
            status = "ok" if not s["diverged"] and not s["error"] else "stopped/not run"
            lines.append(
                f"| {s['controller']} | {s['observer']} | {fmt(s['rms_abs_e_rest'], '.2e')} | "
                f"{fmt(s['max_abs_tau'], '.1f')} | {fmt(s['tau_tv_per_s'], '.1f')} | {status} |"
            )
        lines.append("")
        print("\n".join(lines[-len(sums) - 5 :]), flush=True)
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps({"duration_s": a.duration, "tables": out}, indent=1))
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
