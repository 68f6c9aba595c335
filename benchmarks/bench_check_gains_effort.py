"""The brackets of check-gains that issue 26 asks to close, with their widths and times.

* the paper's scenario (``RunConfig()``, the command ``uv run robotfb check-gains``: effort 1,
  default floor, with the sensitivity study): the width of the rho_o bracket (<= 5% asked)
  and the time of the whole check;
* the gains of examples/theorem_gains.toml with Kc = 899.5, or with Ko1 = 7.7e7, on the
  region of the issue (sigma floor sigma_min(J(q0)) = 0.1065..., the default before the 1%
  margin), at effort 1 and 4: are (51) and (52) decided?

Writes a list of ``{"figure", "value", "target", "note"}`` rows (the table of
``{{ bench check_gains_effort.json }}`` in docs/check-gains.md), each with the raw record of
the run (``after``) and, with ``--before FILE``, the record of the same case in FILE (this
script's output on an earlier commit, ``before``):

    uv run python benchmarks/bench_check_gains_effort.py [OUT.json] [--before BEFORE.json]

CPU seconds are the steadier number on a shared machine; wall seconds are what a user waits.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import time
from pathlib import Path

from robotfb.config import RunConfig, load_config
from robotfb.sim.build import build
from robotfb.theorem import planar2_loop as P
from robotfb.theorem.check_region import plant2
from robotfb.theorem.conditions import check_gains
from robotfb.theorem.interval import Interval

ROOT = Path(__file__).parent.parent
EXAMPLE = ROOT / "examples" / "theorem_gains.toml"


def _commit() -> str:
    try:
        out = subprocess.run(
            ["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            check=True,
        )
        return out.stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def _width(b: list[float]) -> float:
    return (b[1] - b[0]) / b[0] * 100 if b[0] > 0 else math.inf


def _run(name: str, setup, effort: float, floor: float | None, sensitivity: bool) -> dict:
    w0, c0 = time.perf_counter(), time.process_time()
    c = check_gains(setup, effort=effort, sensitivity=sensitivity, sigma_floor=floor)
    rec = {
        "case": name,
        "effort": effort,
        "sigma_floor": floor,
        "verdict": c.verdict,
        "conditions": {r.name: r.status for r in c.conditions if r.name in ("(51)", "(52)")},
        "rho_c": [c.bounds["rho_c"].lo, c.bounds["rho_c"].hi],
        "rho_o": [c.bounds["rho_o"].lo, c.bounds["rho_o"].hi],
        "kn_interval": None if c.kn_interval is None else list(c.kn_interval),
        "tolerance": c.region.get("bnb_tolerance"),
        "wall_s": round(time.perf_counter() - w0, 1),
        "cpu_s": round(time.process_time() - c0, 1),
        "load_after": os.getloadavg(),
    }
    rec["rho_o_width_pct"] = round(_width(rec["rho_o"]), 3)
    print(json.dumps(rec), flush=True)
    return rec


def cases() -> list[dict]:
    """Run every case with the code in the working tree."""
    out = [_run("paper", build(RunConfig()), 1.0, None, True)]
    for name, change in (("Kc = 899.5", {"Kc": 899.5}), ("Ko1 = 7.7e7", {"Ko1": 7.7e7})):
        cfg = load_config(EXAMPLE)
        cfg = cfg.model_copy(update={"gains": cfg.gains.model_copy(update=change)})
        s = build(cfg)
        floor = float(P.sigma_min_J(plant2(s, 1.0), P.cos(Interval(s.initial.q0[1]))).lo)
        for effort in (1.0, 4.0):
            out.append(_run(name, s, effort, floor, False))
    return out


def _describe(r: dict) -> str:
    lo, hi = r["rho_o"]
    conds = ", ".join(f"{k} {v}" for k, v in r["conditions"].items())
    return f"rho_o [{lo:.6g}, {hi:.6g}] ({r['rho_o_width_pct']:.2f}% wide); {conds}"


def rows(after: list[dict], before: list[dict] | None, commits: tuple[str, str]) -> list[dict]:
    """The figure rows of the docs' table."""
    old = {(r["case"], r["effort"]): r for r in (before or [])}
    out = []
    for r in after:
        key = (r["case"], r["effort"])
        b = old.get(key)
        if r["case"] == "paper":
            target = "rho_o <= 5% wide within 60 s"
        else:
            target = "(51) and (52) decided at effort 4" if r["effort"] == 4 else ""
        note = f"{r['wall_s']} s wall, {r['cpu_s']} s CPU ({commits[0]})"
        if b is not None:
            note += (
                f"; before ({commits[1]}): {_describe(b)}, {b['wall_s']} s wall, {b['cpu_s']} s CPU"
            )
        out.append(
            {
                "figure": f"{r['case']}, effort {r['effort']:g}",
                "value": _describe(r),
                "target": target,
                "note": note,
                "after": r,
                "before": b,
                "before_commit": commits[1],
            }
        )
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", nargs="?", default=str(ROOT / "benchmarks" / "check_gains_effort.json"))
    ap.add_argument("--before", help="this script's output on an earlier commit")
    args = ap.parse_args()
    after = cases()
    before, bcommit = None, "-"
    if args.before:
        data = json.loads(Path(args.before).read_text(encoding="utf-8"))
        before = [r["after"] for r in data]
        bcommit = str(data[0].get("commit", "-")).split()[0] if data else "-"
    res = rows(after, before, (_commit(), bcommit))
    for r in res:
        r["commit"] = _commit()
    Path(args.out).write_text(
        json.dumps(res, indent=1, default=lambda x: None if math.isnan(x) else x) + "\n"
    )


if __name__ == "__main__":
    main()
