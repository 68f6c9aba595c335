"""First contact: the wall time of the commands a new user runs first, each from an empty numba
cache, as the user runs them (default settings: the compile helper on), side by side in one run
with the machine's load stated next to each figure (issue 20, item 2).

Run:  uv run python benchmarks/first_contact.py [--cases NAME,...] [--out FILE.json]

Cases (each a whole process, ``NUMBA_CACHE_DIR`` a new temporary directory, run in a temporary
working directory; ``1cpu`` runs pinned to one CPU with ``taskset -c 0``):

- ``planar2``: ``robotfb simulate --robot planar2`` (the README's first command, 60 s simulated);
- ``ur5``: ``robotfb simulate --robot ur5`` (20 s simulated);
- ``planar2-1cpu``, ``ur5-1cpu``: the same on one CPU;
- ``compare-all-ur5``: ``robotfb compare --all --robot ur5`` (every registered observer);
- ``controllers-x-observers-ur5``: ``robotfb compare --robot ur5`` with every registered
  controller x every registered observer (``--controller`` and ``--observer`` repeated).

The targets of issue 20 are printed next to each figure (planar2 <= 4 s, UR5 <= 8 s, one CPU
within 1.5x of those, compare --all <= 20 s, controllers x observers <= 40 s). Writes JSON
(default ``benchmarks/results/first_contact.json``) and, for the docs, its table of figures
(``first_contact_table.json`` next to it: ``{{ bench results/first_contact_table.json }}``);
``--table-only`` writes that table from an existing JSON without measuring.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PY = [sys.executable, "-c", "from robotfb.cli import main; main()"]


def _names(group: str) -> list[str]:
    from importlib.metadata import entry_points

    return sorted({ep.name for ep in entry_points(group=group)})


def cases() -> dict[str, tuple[list[str], float]]:
    """Name -> (command after ``robotfb``, target in s)."""
    obs = [a for o in _names("robotfb.observers") if o != "model-free" for a in ("-o", o)]
    ctl = [a for c in _names("robotfb.controllers") if c != "paper" for a in ("--controller", c)]
    return {
        "planar2": (["simulate", "--robot", "planar2"], 4.0),
        "ur5": (["simulate", "--robot", "ur5"], 8.0),
        "planar2-1cpu": (["simulate", "--robot", "planar2"], 6.0),
        "ur5-1cpu": (["simulate", "--robot", "ur5"], 12.0),
        "compare-all-ur5": (["compare", "--all", "--robot", "ur5"], 20.0),
        "controllers-x-observers-ur5": (["compare", "--robot", "ur5", *ctl, *obs], 40.0),
    }


def _load() -> list[float]:
    return [round(x, 2) for x in os.getloadavg()]


def run(name: str, argv: list[str]) -> dict:
    """One case from an empty cache: wall time, exit code, load before and after."""
    pin = ["taskset", "-c", "0"] if name.endswith("-1cpu") else []
    if pin and shutil.which("taskset") is None:
        return {"skipped": "taskset not found"}
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as wd:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        load0 = _load()
        t0 = time.perf_counter()
        p = subprocess.run([*pin, *PY, *argv], env=env, cwd=wd, capture_output=True, text=True)
        wall = time.perf_counter() - t0
    return {
        "command": "robotfb " + " ".join(argv),
        "one_cpu": bool(pin),
        "wall_s": round(wall, 2),
        "exit": p.returncode,
        "load_before": load0,
        "load_after": _load(),
        "stderr_tail": p.stderr[-400:] if p.returncode not in (0, 1) else "",
    }


def table(res: dict) -> list[dict]:
    """The figures of a run of this script (``{"figure", "value", "target", "note"}`` rows)."""
    rows = []
    for r in res["cases"].values():
        if "wall_s" not in r:
            continue
        cpu = " on one CPU (taskset)" if r["one_cpu"] else ""
        rows.append({
            "figure": f"first `{r['command']}` from an empty cache{cpu}",
            "value": f"{r['wall_s']:.1f} s",
            "target": f"<= {r['target_s']:g} s" + (" (met)" if r.get("met") else " (not met)"),
            "note": f"wall time, exit {r['exit']}; load {r['load_before'][0]} -> "
                    f"{r['load_after'][0]}",
        })  # fmt: skip
    return rows


def _write_table(out: Path, res: dict) -> None:
    dest = out.with_name(out.stem + "_table.json")
    dest.write_text(json.dumps(table(res), indent=1) + "\n")
    print("wrote", dest)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default=",".join(cases()))
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "first_contact.json"))
    ap.add_argument("--table-only", action="store_true", help="the table of an existing --out")
    a = ap.parse_args()
    if a.table_only:
        _write_table(Path(a.out), json.loads(Path(a.out).read_text()))
        return
    table = cases()
    res: dict = {"cpus": len(os.sched_getaffinity(0)), "load_at_start": _load(), "cases": {}}
    for name in a.cases.split(","):
        argv, target = table[name]
        row = run(name, argv)
        row["target_s"] = target
        if "wall_s" in row:
            row["met"] = row["exit"] in (0, 1) and row["wall_s"] <= target
        res["cases"][name] = row
        print(name, json.dumps(row), flush=True)
    res["load_at_end"] = _load()
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps(res, indent=1) + "\n")
    print("wrote", a.out)
    _write_table(Path(a.out), res)


if __name__ == "__main__":
    main()
