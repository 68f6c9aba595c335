"""Compile time per block and per combination from an empty numba cache, and the per-step cost
of calling the kernels through their addresses, side by side in one run (issue 20).

Run:  uv run python benchmarks/bench_compile.py [--robots planar2,ur5] [--observers ...]
      [--repeat N] [--out benchmarks/results_compile.json] [--skip-step] [--skip-compile]

Three measurements, each with the machine's load average stated next to it:

- ``first``: the whole process of ``robotfb simulate --robot R --duration 0.2`` from an empty
  cache (``NUMBA_CACHE_DIR`` a new temporary directory, imports included), for the kernels bound
  (``ROBOTFB_BIND_KERNELS=1``: the observer behind a trampoline, one driver per robot family)
  and inlined (``=0``, the default: the observer compiled into each driver);
  the two alternate run by run.
- ``combinations``: one process per robot and mode, from an empty cache, running the observers
  one after another (0.2 s each): the wall time of each run (the first pays for the robot
  family's kernels, each further one for its combination: its observer's kernels and a driver),
  and, from numba's ``numba:compile`` events, the compile time of each kernel (exclusive of the
  kernels it compiles on the way), summed per block (robot family, observer, driver), with the
  time spent in LLVM (function passes, module passes of the linked module, machine code).
- ``step``: us per sample of a 5 s run, bound and inlined interleaved in one process (thread
  CPU time; best and median of ``--repeat``).
- ``--attribution``: where a first run's compile time goes, in CPU time of the main thread (so
  that a loaded machine inflates it less than wall time): one process per robot and variant
  from an empty cache, ``simulate`` of the model-free observer for 0.2 s, numba's
  ``numba:compile`` events summed per block (driver, controller, observer, robot family, the
  loop's own kernels, numba's library) and LLVM's passes. Variants: this tree without the
  compile helper, this tree with it (the main process's CPU: what the helper took off it), and
  with ``--old-src DIR`` (the ``src`` directory of an older checkout, run on this environment)
  that tree without the helper. Writes ``benchmarks/results/compile_attribution.json`` (a
  table of figures for the docs) and ``compile_attribution_detail.json`` (every kernel).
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
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
OBSERVERS = ("model-free", "high-gain", "kalman", "levant", "dirty-derivative", "exact")

PROBE = r"""
import collections, json, sys, time
import numba.core.codegen as cg
from numba.core import event
llvm = collections.defaultdict(float)
def timed(name, f):
    def w(self, *a, **k):
        t0 = time.perf_counter()
        try:
            return f(self, *a, **k)
        finally:
            llvm[name] += time.perf_counter() - t0
    return w
L = cg.CPUCodeLibrary
L._optimize_functions = timed("function passes", L._optimize_functions)
L._optimize_final_module = timed("module passes (linked)", L._optimize_final_module)
L._finalize_final_module = timed("machine code", L._finalize_final_module)
stack, child, per = [], collections.defaultdict(float), []
class R(event.Listener):
    def on_start(self, ev):
        stack.append(time.perf_counter())
    def on_end(self, ev):
        dt = time.perf_counter() - stack.pop()
        d = len(stack)
        f = ev.data["dispatcher"].py_func
        per.append((f"{f.__module__}.{f.__qualname__}", dt - child[d + 1]))
        child[d + 1] = 0.0
        child[d] += dt
event.register("numba:compile", R())
t0 = time.perf_counter()
from robotfb import simulate
out = {"import": time.perf_counter() - t0, "runs": []}
robot, observers = sys.argv[1], sys.argv[2].split(",")
for obs in observers:
    per.clear(); llvm.clear()
    t0 = time.perf_counter()
    simulate({"robot": {"name": robot}, "observer": {"name": obs},
              "simulation": {"duration": 0.2}})
    wall = time.perf_counter() - t0
    blocks = collections.defaultdict(float)
    for name, dt in per:
        if name.startswith("robotfb.sim.driver."):
            blocks["driver"] += dt
        elif name.startswith("robotfb.observers."):
            blocks["observer"] += dt
        elif name.startswith("robotfb.robots."):
            blocks["robot family"] += dt
        else:
            blocks["numba library"] += dt
    out["runs"].append({"observer": obs, "wall": wall, "blocks": dict(blocks),
                        "llvm": dict(llvm), "kernels compiled": len(per)})
print(json.dumps(out))
"""

ATTRIB = r"""
import collections, json, sys, time
import numba.core.codegen as cg
from numba.core import event
clk = time.thread_time
llvm = collections.defaultdict(float)
def timed(name, f):
    def w(self, *a, **k):
        t0 = clk()
        try:
            return f(self, *a, **k)
        finally:
            llvm[name] += clk() - t0
    return w
L = cg.CPUCodeLibrary
L._optimize_functions = timed("function passes", L._optimize_functions)
L._optimize_final_module = timed("module passes", L._optimize_final_module)
L._finalize_final_module = timed("machine code", L._finalize_final_module)
stack, child, per = [], collections.defaultdict(float), []
class R(event.Listener):
    def on_start(self, ev):
        stack.append(clk())
    def on_end(self, ev):
        dt = clk() - stack.pop()
        d = len(stack)
        f = ev.data["dispatcher"].py_func
        per.append((f"{f.__module__}.{f.__qualname__}", dt - child[d + 1]))
        child[d + 1] = 0.0
        child[d] += dt
event.register("numba:compile", R())
t0 = clk()
from robotfb import simulate
imp = clk() - t0
t0 = clk()
simulate({"robot": {"name": sys.argv[1]}, "observer": {"name": "model-free"},
          "simulation": {"duration": 0.2}})
total = clk() - t0
PREFIXES = (("robotfb.sim.driver.", "driver"), ("robotfb.control.", "controller"),
            ("robotfb.observers.", "observer"), ("robotfb.robots.", "robot family"),
            ("robotfb.sim.", "loop kernels"))
blocks = collections.defaultdict(float)
kernels = collections.defaultdict(float)
for name, dt in per:
    kernels[name] += dt
    blocks[next((b for p, b in PREFIXES if name.startswith(p)), "numba library")] += dt
print(json.dumps({"import": imp, "run": total, "compiled": sum(blocks.values()),
                  "blocks": blocks, "llvm": llvm, "kernels": kernels}))
"""


def _commit(src: str) -> str:
    """The short commit of the checkout holding ``src`` (or ``src`` itself)."""
    p = subprocess.run(["git", "-C", src, "rev-parse", "--short", "HEAD"],
                       capture_output=True, text=True)  # fmt: skip
    return p.stdout.strip() or src


def attribution(robots: list[str], old_src: str | None, before_src: str | None,
                only: str | None = None, into: dict | None = None) -> dict:  # fmt: skip
    """Main-thread CPU of a first run's compilation per block, per robot and variant (``only``:
    the variants whose label starts so; ``into``: results to add to)."""
    variants = [("this tree", None, False), ("this tree, with the compile helper", None, True)]
    if before_src:
        label = "before these changes"
        variants[:0] = [(label, before_src, False),
                        (f"{label}, with the compile helper", before_src, True)]  # fmt: skip
    if old_src:
        variants.insert(0, ("older tree", old_src, False))
    if only:
        variants = [v for v in variants if v[0].startswith(only)]
    out: dict = into if into is not None else {}
    for robot in robots:
        out.setdefault(robot, {})
        for label, src, helper in variants:
            with tempfile.TemporaryDirectory() as cache:
                env = _env(cache, False)
                env["ROBOTFB_PRECOMPILE"] = "1" if helper else "0"
                if src:
                    env["PYTHONPATH"] = str(Path(src).resolve())
                load0 = _load()
                p = subprocess.run([sys.executable, "-c", ATTRIB, robot], env=env,
                                   capture_output=True, text=True, cwd=cache)  # fmt: skip
                if p.returncode:
                    raise SystemExit(p.stderr[-3000:])
                res = json.loads(p.stdout.strip().splitlines()[-1])
                res["load before, after"] = [load0, _load()]
                res["commit"] = _commit(src or str(ROOT))
                out[robot][label] = res
                print(
                    f"{robot} / {label}: run {res['run']:.1f} s CPU, compiled "
                    f"{res['compiled']:.1f} s (load {load0} -> {_load()})",
                    flush=True,
                )
    return out


def attribution_rows(res: dict) -> list[dict]:
    """The docs' table (``{{ bench results/compile_attribution.json }}``)."""
    rows = []
    rank = lambda label: (("older", "before", "this").index(label.split()[0]), label)
    for robot, variants in res.items():
        for label in sorted(variants, key=rank):
            r = variants[label]
            blocks = ", ".join(f"{b} {t:.1f}" for b, t in sorted(r["blocks"].items(),
                                                                  key=lambda x: -x[1]))  # fmt: skip
            llvm = sum(r["llvm"].values())
            rows.append({
                "figure": f"{robot}, first run, main-thread CPU: {label}",
                "value": f"{r['run']:.1f} s",
                "target": "",
                "note": f"per block (s, exclusive): {blocks}; of which LLVM {llvm:.1f}; "
                        f"load {r['load before, after'][0][0]} -> {r['load before, after'][1][0]}",
            })  # fmt: skip
    return rows


STEP = r"""
import json, sys, time
from robotfb.config import parse_config
from robotfb.sim import build, engine
robots, repeat = sys.argv[1].split(","), int(sys.argv[2])
out = {}
for robot in robots:
    s = build.build(parse_config({"robot": {"name": robot}, "simulation": {"duration": 5.0}}))
    n = s.config.simulation.n_steps + 1
    times = {"bound": [], "inlined": []}
    for mode in times:  # compile (or load) both drivers first
        engine.BIND_KERNELS = mode == "bound"
        engine.run_setup(s, compiled=True)
    for _ in range(repeat):
        for mode in times:  # interleaved
            engine.BIND_KERNELS = mode == "bound"
            t0 = time.thread_time()
            r = engine.run_setup(s, compiled=True)
            times[mode].append((time.thread_time() - t0) / n * 1e6)
            assert r.completed
    out[robot] = {m: {"best": min(v), "median": statistics.median(v)} for m, v in times.items()}
    b, i = out[robot]["bound"]["best"], out[robot]["inlined"]["best"]
    out[robot]["bound / inlined (best)"] = b / i
print(json.dumps(out))
""".replace("statistics.median", "__import__('statistics').median")


def _load() -> list[float]:
    return [round(x, 2) for x in os.getloadavg()]


def _env(cache: str, bind: bool) -> dict[str, str]:
    return dict(
        os.environ,
        NUMBA_CACHE_DIR=cache,
        ROBOTFB_BIND_KERNELS="1" if bind else "0",
        ROBOTFB_PRECOMPILE="0",
    )


def first_contact(robots: list[str], rounds: int) -> dict:
    """Whole-process wall time of ``robotfb simulate`` from an empty cache, per mode."""
    out: dict = {}
    for robot in robots:
        times: dict[str, list[float]] = {"bound": [], "inlined": []}
        for _ in range(rounds):
            for mode in times:
                with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as wd:
                    cmd = [sys.executable, "-c", "from robotfb.cli import main; main()",
                           "simulate", "--robot", robot, "--duration", "0.2"]  # fmt: skip
                    t0 = time.perf_counter()
                    p = subprocess.run(cmd, env=_env(cache, mode == "bound"), cwd=wd,
                                       capture_output=True, text=True)  # fmt: skip
                    dt = time.perf_counter() - t0
                    if p.returncode not in (0, 1):
                        raise SystemExit(p.stderr[-2000:])
                    times[mode].append(dt)
        out[robot] = {m: {"best": min(v), "median": statistics.median(v)} for m, v in times.items()}
        print(robot, json.dumps(out[robot]), "load", _load(), flush=True)
    return out


def combinations(robots: list[str], observers: list[str]) -> dict:
    """Per-run wall time and per-block compile time of the observers run one after another."""
    out: dict = {}
    for robot in robots:
        out[robot] = {}
        for mode in ("bound", "inlined"):
            with tempfile.TemporaryDirectory() as cache:
                load0 = _load()
                p = subprocess.run(
                    [sys.executable, "-c", PROBE, robot, ",".join(observers)],
                    env=_env(cache, mode == "bound"), capture_output=True, text=True,
                )  # fmt: skip
                if p.returncode:
                    raise SystemExit(p.stderr[-3000:])
                res = json.loads(p.stdout.strip().splitlines()[-1])
                res["load before, after"] = [load0, _load()]
                out[robot][mode] = res
                walls = ", ".join(f"{r['observer']} {r['wall']:.1f}" for r in res["runs"])
                print(f"{robot} {mode}: {walls} (s; load {load0} -> {_load()})", flush=True)
    return out


def step(robots: list[str], repeat: int) -> dict:
    """us per sample, bound and inlined, interleaved in one process (warm cache)."""
    with tempfile.TemporaryDirectory() as cache:
        load0 = _load()
        p = subprocess.run([sys.executable, "-c", STEP, ",".join(robots), str(repeat)],
                           env=_env(cache, True), capture_output=True, text=True)  # fmt: skip
        if p.returncode:
            raise SystemExit(p.stderr[-3000:])
        out = json.loads(p.stdout.strip().splitlines()[-1])
        out["load before, after"] = [load0, _load()]
    print("step", json.dumps(out), flush=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", default="planar2,ur5")
    ap.add_argument("--observers", default=",".join(OBSERVERS))
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--rounds", type=int, default=1, help="first-contact rounds per mode")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results_compile.json"))
    ap.add_argument("--skip-step", action="store_true")
    ap.add_argument("--skip-compile", action="store_true")
    ap.add_argument("--attribution", action="store_true", help="per-block compile CPU only")
    ap.add_argument("--old-src", default=None, help="an older checkout's src/ to compare")
    ap.add_argument("--before-src", default=None, help="src/ before these changes (and helper)")
    ap.add_argument("--only", default=None, help="the variants whose label starts so")
    ap.add_argument("--add", action="store_true", help="add to the existing detail JSON")
    args = ap.parse_args()
    robots = args.robots.split(",")
    if args.attribution:
        d = ROOT / "benchmarks" / "results"
        d.mkdir(parents=True, exist_ok=True)
        detail = d / "compile_attribution_detail.json"
        into = json.loads(detail.read_text()) if args.add and detail.is_file() else None
        att = attribution(robots, args.old_src, args.before_src, args.only, into)
        detail.write_text(json.dumps(att, indent=1) + "\n")
        rows = attribution_rows(att)
        (d / "compile_attribution.json").write_text(json.dumps(rows, indent=1) + "\n")
        print("wrote", d / "compile_attribution.json")
        return
    res: dict = {"cpus": len(os.sched_getaffinity(0)), "load at start": _load()}
    if not args.skip_compile:
        res["first"] = first_contact(robots, args.rounds)
        res["combinations"] = combinations(robots, args.observers.split(","))
    if not args.skip_step:
        res["step"] = step(robots, args.repeat)
    res["load at end"] = _load()
    Path(args.out).write_text(json.dumps(res, indent=1) + "\n")
    print("wrote", args.out)


if __name__ == "__main__":
    main()
