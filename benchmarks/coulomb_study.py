"""The observers under increasing unmodelled Coulomb friction, on planar2 and the UR5 (issue 22).

Run:  uv run python benchmarks/coulomb_study.py [--levels 0,0.5,1,2,4] [--out FILE]

For each robot and each Coulomb level ``Fc`` (N m, every joint; ``[plant] coulomb``, the
smooth model ``Fc tanh(q' / 0.01 rad/s)`` on the plant only: the controller's model has viscous
friction only), ``robotfb.compare`` runs every observer of :data:`OBSERVERS` on the robot's
default scenario (planar2: the paper's, 30 s; UR5: its circle, 20 s; ideal encoders). Printed
(Markdown) and written as JSON: the RMS task error after the 10 s transient
(``rms_abs_e_rest``, mm), the RMS velocity-estimation error (``rms_velocity_error``, rad/s)
and the torque's total variation per second (``tau_tv_per_s``, N m/s, a chattering measure).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import robotfb

OBSERVERS = ["high-gain", "dirty-derivative", "levant", "kalman", "exact"]
ROBOTS = {
    "planar2": {"simulation": {"duration": 30.0}},
    "ur5": {"robot": {"name": "ur5"}, "simulation": {"duration": 20.0}},
}
METRICS = ("rms_abs_e_rest", "rms_velocity_error", "tau_tv_per_s")


def study(levels: list[float]) -> dict:
    """``{robot: {level: {observer: metrics}}}`` (metrics of :data:`METRICS`, or the error)."""
    out: dict = {}
    for robot, cfg in ROBOTS.items():
        for fc in levels:
            run = {**cfg, "plant": {"coulomb": fc}}
            t0 = time.perf_counter()
            rows = robotfb.compare(run, OBSERVERS)
            cell = {}
            for row in rows:
                if row.error is not None:
                    cell[row.name] = {"error": row.error}
                    continue
                m = row.runs[0]
                cell[row.name] = {k: m[k] for k in METRICS} | {
                    "completed": m["completed"],
                    "stop_cause": m["stop_cause"],
                }
            out.setdefault(robot, {})[str(fc)] = cell
            print(f"{robot} Fc = {fc:g} N m: {time.perf_counter() - t0:.1f} s", flush=True)
    return out


def _fmt(m: dict, key: str, scale: float, digits: int) -> str:
    if "error" in m:
        return "refused"
    if not m["completed"]:
        return "stopped"
    return f"{m[key] * scale:.{digits}g}"


def markdown(res: dict) -> str:
    """One table per robot and metric: observers down, Coulomb levels across."""
    lines = []
    heads = {
        "rms_abs_e_rest": ("RMS |e| after 10 s [mm]", 1e3, 3),
        "rms_velocity_error": ("RMS |qh' - q'| [rad/s]", 1.0, 3),
        "tau_tv_per_s": ("torque variation [N m/s]", 1.0, 4),
    }
    for robot, by_level in res.items():
        levels = list(by_level)
        names = list(by_level[levels[0]])
        for key, (title, scale, digits) in heads.items():
            lines.append(f"\n**{robot}: {title}**, Coulomb Fc [N m] across\n")
            lines.append("| observer | " + " | ".join(levels) + " |")
            lines.append("|---|" + "---:|" * len(levels))
            for name in names:
                cells = [_fmt(by_level[lv][name], key, scale, digits) for lv in levels]
                lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--levels", default="0,0.5,1,2,4")
    ap.add_argument("--out", default=str(Path(__file__).with_name("results_coulomb_study.json")))
    a = ap.parse_args()
    res = study([float(x) for x in a.levels.split(",")])
    Path(a.out).write_text(json.dumps(res, indent=1) + "\n")
    print(markdown(res))


if __name__ == "__main__":
    main()
