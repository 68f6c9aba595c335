"""Peak memory and Ctrl-C latency of every command on large-but-valid input (issue 25).

usage: uv run python benchmarks/hostile_limits.py [OUT.json] [--only compare-seeds,sweep,...]
       [--label NAME]

``--label`` files the results under that name (default ``this``); the ``before`` figures were
made by running this script with ``PYTHONPATH`` pointing at the previous commit's ``src``.

Each command runs in a fresh process (``python -m robotfb.cli``) under a small wrapper that
reports the peak resident set size of the command (``resource.getrusage(RUSAGE_CHILDREN)``:
the largest process among the command and its waited-for children, MB). For the commands that
run for long, a second run gets SIGINT once the command has started its work (after its first
line on stderr, or ``delay`` s) and records the time from SIGINT to exit (s), the exit code (130
expected) and whether the files it saves were written.

``compare --seeds N`` is measured at N = 4, 32 and 128 (short runs): its peak memory must be
flat in N. Writes the JSON (default ``benchmarks/results_hostile_limits.json``).
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import tempfile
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
CLI = [str(Path(sys.executable).with_name("robotfb"))]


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


def interrupt(args: list[str], cwd: str, delay: float, files: list[str]) -> dict:
    """Send SIGINT ``delay`` s after the start of ``robotfb ARGS``: the time to exit (s), the
    exit code and the saved files present."""
    for f in files:
        Path(cwd, f).unlink(missing_ok=True)
    p = subprocess.Popen(
        [*CLI, *args], cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        preexec_fn=_default_sigint,
    )  # fmt: skip
    time.sleep(delay)
    if p.poll() is not None:
        return {"exit": p.returncode, "note": f"ended before SIGINT at {delay} s"}
    t0 = time.perf_counter()
    p.send_signal(signal.SIGINT)
    try:
        rc = p.wait(timeout=30)
    except subprocess.TimeoutExpired:
        p.kill()
        rc = p.wait()
    return {
        "exit": rc,
        "sigint_to_exit_s": round(time.perf_counter() - t0, 3),
        "files_written": {f: Path(cwd, f).is_file() for f in files},
    }


def commands(d: str) -> dict[str, dict]:
    """Every command on a large-but-valid input: args, and for Ctrl-C the delay and files."""
    ex = str(ROOT / "examples")
    many = ["compare", "-o", "kalman", "--seeds", "256", "--duration", "5", "--noise", "1e-4"]
    return {
        "simulate": {"args": ["simulate", "--duration", "200", "--save", "run.npz"]},
        "compare": {"args": [*many, "--plot", "cmp.png"], "sigint": (10.0, ["cmp.png"])},
        # Ctrl-C to exit without the figure's drawing (seconds alone)
        "compare-no-plot": {"args": many, "sigint": (10.0, [])},
        "sweep": {
            "args": [
                "sweep",
                "--vary",
                "gains.Kc=5:50:2000",
                "--duration",
                "2",
                "--jobs",
                "2",
                "--out",
                "sweep.csv",
            ],
            "sigint": (10.0, ["sweep.csv"]),
        },
        "tune": {
            "args": [
                "tune",
                "--vary",
                "gains.Kc=5:50",
                "--trials",
                "200",
                "--duration",
                "2",
                "--transient",
                "1",
                "--storage",
                "sqlite:///study.db",
            ],
            "sigint": (10.0, ["study.db"]),
        },
        "roa": {
            "args": ["roa", "--samples", "2000", "--duration", "2", "--plot", "roa.png"],
            "sigint": (10.0, ["roa.png"]),
        },
        "check-gains": {"args": ["check-gains", "--samples", "20000"]},
        "stability": {"args": ["stability", "--no-max-dt"]},
        "report": {"args": ["report", "run.npz", "--out", "report.html"]},
        "plot": {"args": ["plot", "run.npz", "--plot", "run.png"]},
        "animate": {"args": ["animate", "run.npz", "--out", "run.html"]},
        "warmup": {"args": ["warmup"]},
        "config": {"args": ["config", "--config", f"{ex}/paper.toml", "--out", "c.toml"]},
    }


def main(argv: list[str]) -> None:
    default = HERE / "results_hostile_limits.json"
    out = Path(argv[0]) if argv and not argv[0].startswith("--") else default
    only = None
    if "--only" in argv:
        only = set(argv[argv.index("--only") + 1].split(","))
    label = argv[argv.index("--label") + 1] if "--label" in argv else "this"
    whole: dict = json.loads(out.read_text()) if out.is_file() else {}
    data = whole.setdefault(label, {})
    with tempfile.TemporaryDirectory() as d:
        if only is None or "compare-seeds" in only:
            rows = {}
            for n in (1, 4, 32, 128):  # the first compiles (not a result)
                args = ["compare", "-o", "kalman", "--seeds", str(n), "--duration", "30",
                        "--noise", "1e-4", "--plot", "cmp.png"]  # fmt: skip
                rows[str(n)] = measure(args, d)
                print("compare --seeds", n, rows[str(n)], flush=True)
            rows.pop("1")
            data["compare_seeds"] = rows
        for name, c in commands(d).items():
            if only is not None and name not in only:
                continue
            rec = measure(c["args"], d)
            if "sigint" in c:
                delay, files = c["sigint"]
                rec["ctrl_c"] = interrupt(c["args"], d, delay, files)
            print(name, rec, flush=True)
            data.setdefault("commands", {})[name] = rec
    whole["note"] = (
        "peak_rss_mb: largest process among the command and its children "
        "(getrusage RUSAGE_CHILDREN); ctrl_c: SIGINT after the delay, time to exit"
    )
    out.write_text(json.dumps(whole, indent=1) + "\n")
    print("wrote", out)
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
        cc = rec.get("ctrl_c")
        if cc and "sigint_to_exit_s" in cc:
            note = f"exit {cc['exit']}; files kept: {cc['files_written']}"
            rows.append({"figure": f"{name}: SIGINT to exit, s", "value": cc["sigint_to_exit_s"],
                         "target": "< 1, exit 130", "note": note})  # fmt: skip
    path = HERE / "results" / "hostile_limits.json"
    path.write_text(json.dumps(rows, indent=1) + "\n")
    print("wrote", path)


if __name__ == "__main__":
    if sys.argv[1:] == ["--figures"]:
        write_figures(json.loads((HERE / "results_hostile_limits.json").read_text()))
    else:
        main(sys.argv[1:])
