"""Joint drift of a redundant arm (Panda, 7 joints, 6 task coordinates) on its default 10 s
periodic circle, with and without the null-space term (robotfb.control.base), per controller.

usage: uv run python benchmarks/null_space_drift.py [--duration 120] [--out FILE.json] [--ns-kp K]
           [--controller NAME ...]

Drift: per joint ``q_i(t_end) - q_i(0)`` (the arm is back at its initial task pose after whole
periods of the circle, so what remains is self-motion; the first period's transient is in it)
and ``q_i(t_end) - q_i(10 s)`` (whole periods after the first); tracking: RMS |e| after the
first 10 s. Writes JSON (default benchmarks/results/null_space_drift.json).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

import robotfb


def measure(
    controller: str, null_space: bool, duration: float, ns_kp: float | None = None
) -> dict[str, object]:
    """One Panda run: drift per joint (rad) over whole periods and the RMS task error (m)."""
    ctl: dict[str, object] = {"name": controller, "null_space": null_space}
    if ns_kp is not None and null_space:
        ctl["ns_kp"] = ns_kp
    cfg = {
        "robot": {"name": "panda"},
        "controller": ctl,
        "simulation": {"duration": duration},
    }
    r = robotfb.simulate(cfg)
    period = 10.0
    drift = r.q[-1] - r.q[0]
    later = r.q[-1] - r.q[int(np.searchsorted(r.t, period - 1e-9))]
    e = np.linalg.norm(r.e, axis=1)[r.t >= period]
    return {
        "controller": controller,
        "null_space": null_space,
        "duration_s": float(r.t[-1]),
        "completed": bool(r.completed),
        "drift_rad": [round(float(d), 5) for d in drift],
        "max_abs_drift_rad": round(float(np.abs(drift).max()), 5),
        "max_abs_drift_after_10s_rad": round(float(np.abs(later).max()), 5),
        "rms_abs_e_after_10s_m": float(np.sqrt(np.mean(e**2))),
    }


def add_ratios(rows: list[dict]) -> None:
    """``rms_vs_off`` of each row with the term on: its RMS |e| over the same controller's
    with the term off (None when that row was not run)."""
    off = {r["controller"]: r["rms_abs_e_after_10s_m"] for r in rows if not r["null_space"]}
    for r in rows:
        base = off.get(r["controller"]) if r["null_space"] else None
        r["rms_vs_off"] = r["rms_abs_e_after_10s_m"] / base if base else None


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=120.0)
    ap.add_argument("--out", default="benchmarks/results/null_space_drift.json")
    ap.add_argument("--controller", action="append")
    ap.add_argument("--ns-kp", type=float, default=None, help="controller.ns_kp of the runs on")
    a = ap.parse_args()
    names = a.controller or ["paper", "pd-gravity", "computed-torque", "slotine-li", "sliding-mode"]
    rows = []
    for name in names:
        for ns in (False, True):
            row = measure(name, ns, a.duration, a.ns_kp)
            print(json.dumps(row), flush=True)
            rows.append(row)
    add_ratios(rows)
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps({"duration_s": a.duration, "rows": rows}, indent=1))
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
