"""Bounds of the many-run commands: memory against the number of runs, Ctrl-C latency, and
worker processes after the parent is killed. Writes benchmarks/results_many_bounds.json.

usage: uv run python benchmarks/bench_many_bounds.py [memory] [ctrlc] [orphans] [--runs N,...]
       [--src PATH] [--json OUT.json]
(--src: another tree's src/ on PYTHONPATH, e.g. a checkout of main)

* memory: ``robotfb sweep --jobs 1`` over ``gains.Kc=1:100:N`` of a 0.01 s scenario; the
  command's peak RSS (``ru_maxrss`` of the child), MB.
* ctrlc: each command started in its own process, SIGINT once it has made progress; seconds
  from the signal to its exit, and the exit code.
* orphans: ``robotfb sweep --jobs 2`` killed with SIGKILL once rows appear; how many of its
  worker processes are alive 0.5, 1, 2 and 5 s later.
"""

from __future__ import annotations

import json
import os
import resource
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

OUT = Path(__file__).with_name("results_many_bounds.json")


def _env(src: str | None) -> dict[str, str]:
    env = dict(os.environ)
    if src:
        env["PYTHONPATH"] = src
    return env


def _cmd(*args: str) -> list[str]:
    boot = "import sys; from robotfb.cli import main; sys.argv[0] = 'robotfb'; main()"
    return [sys.executable, "-c", boot, *args]


def memory(runs: list[int], src: str | None) -> dict[str, float]:
    out: dict[str, float] = {}
    for n in runs:
        with tempfile.TemporaryDirectory() as d:
            csv = os.path.join(d, "s.csv")
            before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
            t0 = time.perf_counter()
            p = subprocess.run(
                _cmd("sweep", "--vary", f"gains.Kc=1:100:{n}", "--duration", "0.01", "--jobs",
                     "1", "--out", csv, "--json"),
                capture_output=True, text=True, env=_env(src),
            )  # fmt: skip
            rss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
            ok = p.returncode == 0
            out[str(n)] = round(rss / 1024, 1) if rss > before else float("nan")
            print(f"{n} runs: peak RSS {rss / 1024:.1f} MB (max so far), "
                  f"{time.perf_counter() - t0:.1f} s, rc {p.returncode}", flush=True)  # fmt: skip
            if not ok:
                print(p.stderr[-400:])
    return out


def _until(pred, limit: float) -> bool:
    t = time.monotonic() + limit
    while time.monotonic() < t:
        if pred():
            return True
        time.sleep(0.02)
    return False


def ctrlc(src: str | None) -> dict[str, list]:
    res: dict[str, list] = {}
    with tempfile.TemporaryDirectory() as d:
        cases = {
            "sweep": (_cmd("sweep", "--vary", "gains.Kc=1:100:4000", "--duration", "2",
                           "--jobs", "2", "--out", f"{d}/s.csv"), f"{d}/s.csv"),
            "roa": (_cmd("roa", "--samples", "4000", "--duration", "2"), None),
            "compare": (_cmd("compare", "--all", "--seeds", "400", "--duration", "2"), None),
            "tune": (_cmd("tune", "--vary", "gains.Kc=1:100", "--trials", "4000", "--duration",
                          "2", "--transient", "1", "--storage", f"sqlite:///{d}/t.db"), None),
        }  # fmt: skip
        for name, (cmd, path) in cases.items():
            p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                 env=_env(src), text=True)  # fmt: skip
            if path:
                _until(lambda p=path: os.path.exists(p) and os.path.getsize(p) > 2000, 300)
            else:
                time.sleep(25)  # past the imports and the first compiled run
            p.send_signal(signal.SIGINT)
            t0 = time.monotonic()
            try:
                p.communicate(timeout=60)
                dt = time.monotonic() - t0
            except subprocess.TimeoutExpired:
                p.kill()
                p.communicate()
                dt = float("inf")
            res[name] = [round(dt, 2), p.returncode]
            print(f"{name}: exit {p.returncode} {dt:.2f} s after SIGINT", flush=True)
    return res


def _children(pid: int) -> list[int]:
    try:
        text = Path(f"/proc/{pid}/task/{pid}/children").read_text()
    except OSError:
        return []
    return [int(x) for x in text.split()]


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.split(") ", 1)[1][0] != "Z"


def orphans(src: str | None) -> dict[str, int]:
    with tempfile.TemporaryDirectory() as d:
        csv = f"{d}/s.csv"
        p = subprocess.Popen(
            _cmd("sweep", "--vary", "gains.Kc=1:100:4000", "--duration", "2", "--jobs", "2",
                 "--out", csv),
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=_env(src),
        )  # fmt: skip
        _until(lambda: os.path.exists(csv) and os.path.getsize(csv) > 2000, 300)
        kids = _children(p.pid)
        p.send_signal(signal.SIGKILL)
        p.wait()
        t0 = time.monotonic()
        out = {"workers": len(kids)}
        for at in (0.5, 1.0, 2.0, 5.0):
            time.sleep(max(at - (time.monotonic() - t0), 0))
            out[f"alive_after_{at:g}s"] = sum(_alive(k) for k in kids)
        for k in kids:  # clean up what is left (by pid: only this benchmark's processes)
            if _alive(k):
                os.kill(k, signal.SIGKILL)
        print(out, flush=True)
        return out


def main() -> None:
    args = sys.argv[1:]
    src = None
    if "--src" in args:
        src = args[args.index("--src") + 1]
    runs = [1000, 100_000]
    if "--runs" in args:
        runs = [int(x) for x in args[args.index("--runs") + 1].split(",")]
    what = [a for a in args if a in ("memory", "ctrlc", "orphans")] or [
        "memory",
        "ctrlc",
        "orphans",
    ]
    out = Path(args[args.index("--json") + 1]) if "--json" in args else OUT
    label = "src=" + src if src else "this tree"
    results = json.loads(out.read_text()) if out.exists() else {}
    mine = results.setdefault(label, {})
    if "memory" in what:
        mine["peak_rss_mb_by_runs"] = memory(runs, src)
    if "ctrlc" in what:
        mine["sigint_to_exit_s_and_code"] = ctrlc(src)
    if "orphans" in what:
        mine["workers_after_sigkill"] = orphans(src)
    out.write_text(json.dumps(results, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    main()
