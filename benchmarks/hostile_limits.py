"""Peak memory and Ctrl-C latency of every command on large-but-valid input (issue 25).

usage: uv run python benchmarks/hostile_limits.py [OUT.json] [--only NAME,...] [--label NAME]
       [--no-rss] [--no-ctrl-c] [--repeat N]

``--label`` files the results under that name (default ``this``); ``before`` figures are made
by running this script with ``PYTHONPATH`` pointing at the previous commit's ``src``. ``--only``
takes command names (``compare``, ``compare-seeds``) and Ctrl-C variants (``compare --plot``).
Results of the commands not run are kept from the file.

Peak memory: each command runs in a fresh process (``python -m robotfb.cli``) under a small
wrapper that reports the peak resident set size of the command
(``resource.getrusage(RUSAGE_CHILDREN)``: the largest process among the command and its
waited-for children, MB). ``compare --seeds N`` is measured at N = 4, 32 and 128 (short runs):
its peak memory must be flat in N.

Ctrl-C: every command, with and without ``--plot`` where it has one, runs ``--repeat`` times
(default 3) with stdout and stderr on a pseudo-terminal, so that its progress bar is drawn.
SIGINT is sent to the command's process group (as a terminal sends it) once the run is in its
loop: when the progress output shows the first completed unit (a run of ``compare``, a row of
``sweep``, a trial of ``tune``, a sample of ``roa``, 1 % of ``simulate``, a bracket of
``check-gains``, a combination of ``warmup``); a command without a loop (``report``,
``animate``, ``plot``, ``config``, ``stability``) gets it at half its uninterrupted run time.
Recorded: the time from SIGINT to the exit (s; best and median of the repeats), the exit
codes, the last two lines of output (what the command says of the stop), whether a process of
the group outlived it by 1 s, and whether every asked-for output exists and is complete: a PNG
read back by ``matplotlib.image.imread``, a CSV or Parquet file by pandas, an NPZ by numpy
(every array), a study by sqlite3, an HTML page ending in ``</html>``. The load average (1 min)
before and after is stored with the results. Writes the JSON (default
``benchmarks/results_hostile_limits.json``) and the docs table
``benchmarks/results/hostile_limits.json``.
"""

from __future__ import annotations

import fcntl
import json
import os
import pty
import re
import signal
import sqlite3
import statistics
import struct
import subprocess
import sys
import tempfile
import termios
import threading
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
#: the wrapper: runs argv[1:], prints the child's exit code and peak RSS (kB on Linux)
WRAP = (
    "import resource, subprocess, sys\n"
    "p = subprocess.Popen(sys.argv[1:])\n"
    "import signal\n"
    "signal.signal(signal.SIGINT, lambda *a: p.send_signal(signal.SIGINT))\n"
    "rc = p.wait()\n"
    "print('RSS', rc, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, flush=True)\n"
)
#: seconds a command may take before it is killed (not measured)
TIMEOUT = 900
#: seconds a command may take to show its first completed unit
READY_TIMEOUT = 600
CLI = [str(Path(sys.executable).with_name("robotfb"))]
ANSI = re.compile(r"\x1b\[[0-9;?]*[A-Za-z]|\x1b[()][A-Z0-9]|[\x00-\x08\x0e-\x1f]")


def measure(args: list[str], cwd: str) -> dict:
    """Peak RSS (MB) and exit code of ``robotfb ARGS``."""
    t0 = time.perf_counter()
    try:
        p = subprocess.run(
            [sys.executable, "-c", WRAP, *CLI, *args],
            cwd=cwd, capture_output=True, text=True, timeout=TIMEOUT,
        )  # fmt: skip
    except subprocess.TimeoutExpired:
        return {"exit": None, "note": f"still running after {TIMEOUT} s (killed)"}
    line = [x for x in p.stdout.splitlines() if x.startswith("RSS ")][-1].split()
    return {
        "exit": int(line[1]),
        "peak_rss_mb": round(int(line[2]) / 1024, 1),
        "seconds": round(time.perf_counter() - t0, 2),
        "stderr_tail": p.stderr.strip().splitlines()[-1:] if int(line[1]) else [],
    }


def _default_sigint() -> None:  # in the child, before exec
    """Ctrl-C as on a terminal: a background shell's children inherit SIGINT ignored."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def complete(path: Path) -> bool | str:
    """Whether an output file exists and reads back whole (``True``), else why not."""
    if not path.is_file():
        return "missing"
    try:
        suffix = path.suffix.lower()
        if suffix == ".png":
            import matplotlib.image

            img = matplotlib.image.imread(path)
            return bool(img.ndim == 3 and img.shape[0] > 100 and img.shape[1] > 100)
        if suffix in (".csv", ".parquet"):
            import pandas as pd

            df = pd.read_csv(path) if suffix == ".csv" else pd.read_parquet(path)
            return bool(len(df) > 0) or "no rows"
        if suffix == ".npz":
            import numpy as np

            with np.load(path, allow_pickle=False) as z:
                return bool(all(z[k].size >= 0 for k in z.files) and "t" in z.files)
        if suffix == ".db":
            with sqlite3.connect(path) as con:
                n = con.execute("select count(*) from trials").fetchone()[0]
            return bool(n > 0) or "no trials"
        if suffix in (".html", ".htm"):
            return path.read_text(errors="replace").rstrip().endswith("</html>") or "truncated"
        return path.stat().st_size > 0
    except Exception as exc:  # any failure to read back is "not complete"
        return f"{type(exc).__name__}: {str(exc)[:80]}"


def alive(group: int) -> list[int]:
    """The processes of a process group that are alive (not zombies waiting to be reaped)."""
    out = []
    for d in Path("/proc").iterdir():
        try:
            stat = (d / "stat").read_text()
        except (OSError, ValueError):
            continue
        fields = stat[stat.rindex(")") + 2 :].split()  # state, ppid, pgrp, ...
        if int(fields[2]) == group and fields[0] != "Z":
            out.append(int(d.name))
    return out


def interrupt(args: list[str], cwd: str, ready: str | float, files: list[str]) -> dict:
    """One Ctrl-C of ``robotfb ARGS``: SIGINT when stderr matches the regular expression
    ``ready`` (a number: that many seconds after the start); the time to exit (s), the exit
    code, the last line of stderr and the asked-for files read back."""
    for f in files:
        Path(cwd, f).unlink(missing_ok=True)
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 40, 120, 0, 0))
    env = {**os.environ, "TERM": "xterm-256color", "COLUMNS": "120"}
    t_start = time.perf_counter()
    p = subprocess.Popen(
        [*CLI, *args], cwd=cwd, stdin=subprocess.DEVNULL, stdout=slave, stderr=slave,
        preexec_fn=_default_sigint, env=env, process_group=0,
    )  # fmt: skip
    os.close(slave)
    chunks: list[bytes] = []

    def read() -> None:
        while True:
            try:
                b = os.read(master, 65536)
            except OSError:
                return
            if not b:
                return
            chunks.append(b)

    reader = threading.Thread(target=read, daemon=True)
    reader.start()

    def text() -> str:
        return ANSI.sub("", b"".join(chunks).decode(errors="replace").replace("\r", "\n"))

    deadline = t_start + (ready if isinstance(ready, float) else READY_TIMEOUT)
    while time.perf_counter() < deadline and p.poll() is None:
        if isinstance(ready, str) and re.search(ready, text()):
            break
        time.sleep(0.02)
    waited = round(time.perf_counter() - t_start, 2)
    if p.poll() is not None:
        reader.join(2)
        os.close(master)
        return {"exit": p.returncode, "note": f"ended before SIGINT ({waited} s)"}
    if isinstance(ready, str) and time.perf_counter() >= deadline:
        p.kill()
        p.wait()
        os.close(master)
        return {"exit": None, "note": f"no {ready!r} within {READY_TIMEOUT} s (killed)"}
    t0 = time.perf_counter()
    os.killpg(p.pid, signal.SIGINT)  # as a terminal does: the whole foreground group
    try:
        rc = p.wait(timeout=60)
    except subprocess.TimeoutExpired:
        p.kill()
        rc = p.wait()
    latency = time.perf_counter() - t0
    time.sleep(1.0)
    left = alive(p.pid)  # a worker of the command still alive 1 s after it exited
    if left:
        os.killpg(p.pid, signal.SIGKILL)
    reader.join(2)
    os.close(master)
    lines = [x.strip() for x in text().splitlines() if x.strip()]
    return {
        "exit": rc,
        "sigint_to_exit_s": round(latency, 3),
        "sigint_after_s": waited,
        "said": [x[:200] for x in lines[-2:]],
        "processes_left_after_1s": len(left),
        "files": {f: complete(Path(cwd, f)) for f in files},
    }


def commands() -> dict[str, dict]:
    """Every command on a large-but-valid input: its args (peak memory)."""
    ex = str(ROOT / "examples")
    many = ["compare", "-o", "kalman", "--seeds", "256", "--duration", "5", "--noise", "1e-4"]
    sweep = ["sweep", "--vary", "gains.Kc=5:50:2000", "--duration", "2", "--jobs", "2",
             "--out", "sweep.csv"]  # fmt: skip
    tune = ["tune", "--vary", "gains.Kc=5:50", "--trials", "200", "--duration", "2",
            "--transient", "1", "--storage", "sqlite:///study.db"]  # fmt: skip
    return {
        "simulate": ["simulate", "--duration", "200", "--save", "run.npz"],
        "compare": [*many, "--plot", "cmp.png"],
        "compare-no-plot": many,
        "sweep": sweep,
        "tune": tune,
        "roa": ["roa", "--samples", "2000", "--duration", "2", "--plot", "roa.png"],
        "check-gains": ["check-gains", "--samples", "20000"],
        "stability": ["stability", "--no-max-dt"],
        "report": ["report", "run.npz", "--out", "report.html"],
        "plot": ["plot", "run.npz", "--plot", "run.png"],
        "animate": ["animate", "run.npz", "--out", "run.html"],
        "warmup": ["warmup"],
        "config": ["config", "--config", f"{ex}/paper.toml", "--out", "c.toml"],
    }


def ctrl_c_cases() -> dict[str, tuple[list[str], str | None, list[str]]]:
    """Ctrl-C variants: args, the stderr pattern of the first completed unit (``None``: half
    the uninterrupted run time) and the files asked for."""
    ex = str(ROOT / "examples")
    sim = ["simulate", "--duration", "50000", "--save", "long.npz"]
    cmp_ = ["compare", "-o", "kalman", "--seeds", "256", "--duration", "5", "--noise", "1e-4"]
    sweep = ["sweep", "--vary", "gains.Kc=5:50:2000", "--duration", "2", "--jobs", "2",
             "--out", "sweep.csv"]  # fmt: skip
    tune = ["tune", "--vary", "gains.Kc=5:50", "--trials", "500", "--duration", "2",
            "--transient", "1", "--storage", "sqlite:///study.db"]  # fmt: skip
    roa = ["roa", "--samples", "5000", "--duration", "2"]
    unit = r"\b[1-9]\d*/\d+\b"
    return {
        "simulate --save": (sim, r"simulating .*?\b[1-9]\d*%", ["long.npz"]),
        "simulate --save --plot": (
            [*sim, "--plot", "long.png"],
            r"simulating .*?\b[1-9]\d*%",
            ["long.npz", "long.png"],
        ),
        "compare": (cmp_, r"done \(\d+/", []),
        "compare --plot": ([*cmp_, "--plot", "cmp.png"], r"done \(\d+/", ["cmp.png"]),
        # the default 60 s runs: a group of 8 seeds takes seconds
        "compare 60 s runs": (
            ["compare", "-o", "kalman", "--seeds", "64", "--noise", "1e-4"],
            r"done \(\d+/",
            [],
        ),
        "sweep": (sweep, "sweep.*" + unit, ["sweep.csv"]),
        "sweep --plot": (
            [*sweep, "--plot", "sweep.png"],
            "sweep.*" + unit,
            ["sweep.csv", "sweep.png"],
        ),
        "tune": (tune, "tune.*" + unit, ["study.db"]),
        "tune --plot": ([*tune, "--plot", "tune.png"], "tune.*" + unit, ["study.db", "tune.png"]),
        "roa": (roa, "roa.*" + unit, []),
        "roa --plot": ([*roa, "--plot", "roa.png"], "roa.*" + unit, ["roa.png"]),
        "check-gains": (["check-gains", "--samples", "20000"], r"bracketing", []),
        "stability": (["stability", "--no-max-dt"], None, []),
        "report": (["report", "run.npz", "--out", "report.html"], None, []),
        "plot": (["plot", "run.npz", "--plot", "run.png"], None, []),
        "animate": (["animate", "run.npz", "--out", "run.html"], None, []),
        "warmup": (["warmup"], r"\[1/\d+\]", []),
        "config": (["config", "--config", f"{ex}/paper.toml", "--out", "c.toml"], None, []),
    }


def ctrl_c(name: str, case: tuple, cwd: str, repeat: int) -> dict:
    """``repeat`` Ctrl-Cs of one variant: each trial, and the best and median latency."""
    args, ready, files = case
    if ready is None:  # no loop: at half the uninterrupted time (the first run warms caches)
        measure(args, cwd)
        t = measure(args, cwd).get("seconds") or 2.0
        ready = round(t / 2, 2)
    trials = []
    for _ in range(repeat):
        if name.startswith("tune"):
            Path(cwd, "study.db").unlink(missing_ok=True)
        trials.append(interrupt(args, cwd, ready, files))
    lat = [x["sigint_to_exit_s"] for x in trials if "sigint_to_exit_s" in x]
    return {
        "args": args,
        "sigint_when": ready if isinstance(ready, float) else f"stderr matches {ready!r}",
        "best_s": min(lat) if lat else None,
        "median_s": statistics.median(lat) if lat else None,
        "exits": [x["exit"] for x in trials],
        "files_complete": all(v is True for x in trials for v in x.get("files", {}).values()),
        "trials": trials,
    }


def load() -> float:
    return round(os.getloadavg()[0], 2)


def main(argv: list[str]) -> None:
    default = HERE / "results_hostile_limits.json"
    out = Path(argv[0]) if argv and not argv[0].startswith("--") else default
    only = None
    if "--only" in argv:
        only = set(argv[argv.index("--only") + 1].split(","))
    label = argv[argv.index("--label") + 1] if "--label" in argv else "this"
    repeat = int(argv[argv.index("--repeat") + 1]) if "--repeat" in argv else 3
    whole: dict = json.loads(out.read_text()) if out.is_file() else {}
    data = whole.setdefault(label, {})
    with tempfile.TemporaryDirectory() as d:
        measure(["simulate", "--duration", "200", "--save", "run.npz"], d)  # for report, plot
        if "--no-rss" not in argv and (only is None or "compare-seeds" in only):
            rows = {}
            for n in (1, 4, 32, 128):  # the first compiles (not a result)
                args = ["compare", "-o", "kalman", "--seeds", str(n), "--duration", "30",
                        "--noise", "1e-4", "--plot", "cmp.png"]  # fmt: skip
                rows[str(n)] = measure(args, d)
                print("compare --seeds", n, rows[str(n)], flush=True)
            rows.pop("1")
            data["compare_seeds"] = rows
        for name, args in commands().items():
            if "--no-rss" in argv or (only is not None and name not in only):
                continue
            rec = measure(args, d)
            print(name, rec, flush=True)
            data.setdefault("commands", {})[name] = rec
        if "--no-ctrl-c" not in argv:
            cc = data.setdefault("ctrl_c", {})
            for name, case in ctrl_c_cases().items():
                if only is not None and name not in only and name.split()[0] not in only:
                    continue
                before = load()
                rec = ctrl_c(name, case, d, repeat)
                rec["load_1min"] = [before, load()]
                print(name, {k: v for k, v in rec.items() if k != "trials"}, flush=True)
                cc[name] = rec
                out.write_text(json.dumps(whole, indent=1) + "\n")  # a partial run keeps these
    whole["note"] = (
        "peak_rss_mb: largest process among the command and its children "
        "(getrusage RUSAGE_CHILDREN); ctrl_c: SIGINT once the run is in its loop (the progress "
        "shows the first completed unit; no loop: at half the run time), best and median of "
        "the repeats, load_1min before and after each variant"
    )
    out.write_text(json.dumps(whole, indent=1) + "\n")
    print("wrote", out)
    if out == default:
        write_figures(whole)


def write_figures(whole: dict) -> None:
    """The figures for the docs (``{{ bench results/hostile_limits.json }}``)."""
    rows = []
    for label in ("before", "this"):
        for n, rec in whole.get(label, {}).get("compare_seeds", {}).items():
            rows.append({
                "figure": f"compare --seeds {n}: peak RSS, MB ({label})",
                "value": rec["peak_rss_mb"], "target": "flat in N, < 1024",
                "note": "compare -o kalman --duration 30 --noise 1e-4 --plot cmp.png",
            })  # fmt: skip
    for name, rec in whole.get("this", {}).get("commands", {}).items():
        rows.append({"figure": f"{name}: peak RSS, MB", "value": rec.get("peak_rss_mb"),
                     "target": "< 1024",
                     "note": f"exit {rec['exit']}; {rec.get('note', '')}"})  # fmt: skip
    before = whole.get("before", {}).get("ctrl_c", {})
    for name, rec in whole.get("this", {}).get("ctrl_c", {}).items():
        if rec.get("median_s") is None:
            continue
        was = before.get(name, {})
        note = (
            f"median of {len(rec['trials'])} (best {rec['best_s']} s); exits {rec['exits']}; "
            f"outputs complete: {rec['files_complete']}; load {rec['load_1min'][0]}"
            + (
                f"; before: {was['median_s']} s, outputs complete: {was['files_complete']}"
                if was.get("median_s") is not None
                else ""
            )
        )
        rows.append({"figure": f"Ctrl-C of {name}: SIGINT to exit, s", "value": rec["median_s"],
                     "target": "< 1, exit 130", "note": note})  # fmt: skip
    path = HERE / "results" / "hostile_limits.json"
    path.write_text(json.dumps(rows, indent=1) + "\n")
    print("wrote", path)


if __name__ == "__main__":
    if sys.argv[1:] == ["--figures"]:
        write_figures(json.loads((HERE / "results_hostile_limits.json").read_text()))
    else:
        main(sys.argv[1:])
