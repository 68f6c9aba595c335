"""Run the example commands the documentation quotes and keep their output.

    uv run python benchmarks/docs_outputs.py [NAME ...]     # all, or the named ones

Each command's output goes to ``docs/outputs/NAME.txt``: its first line is the command
(``$ robotfb ...``), then what it printed (stdout, then stderr; 100 columns, no colour). The
documentation pages insert these files at build time (``{{ output NAME }}``, see
``docs/hooks.py``) and the README quotes some of them; ``tests/test_docs.py`` runs the cheap
ones again and compares (wall times masked), so a quoted number that changed is a failing test;
with ``ROBOTFB_DOCS_ALL=1`` it runs every reproducible one.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "outputs"

#: name -> (arguments of ``robotfb``, run in a scratch directory (writes files), cheap: re-run
#: by the test suite)
COMMANDS: dict[str, tuple[list[str], bool, bool]] = {
    "simulate": (["simulate"], False, True),
    "simulate-short": (["simulate", "--duration", "3"], False, True),
    "simulate-ur5": (["simulate", "--robot", "ur5"], False, False),
    "observers": (["observers"], False, True),
    "compare": (["compare", "--all", "--counts", "4096", "--noise", "2e-4"], False, False),
    "sweep": (
        [
            "sweep",
            "--vary",
            "gains.Ko1=10:1000:8:log",
            "--vary",
            "simulation.dt=0.0005:0.05:8:log",
            "--duration",
            "20",
            "--out",
            "ko1dt.csv",
        ],
        True,
        False,
    ),
    "tune": (
        [
            "tune",
            "--vary",
            "gains.Kc=2:100:log",
            "--vary",
            "gains.Ko1=5:500:log",
            "--vary",
            "gains.Ko3=0.5:20:log",
            "--trials",
            "80",
            "--duration",
            "20",
            "--objective",
            "tracking",
            "--objective",
            "torque-variation",
            "--storage",
            "sqlite:///study.db",
        ],
        True,
        False,
    ),
    "roa": (["roa", "--duration", "20", "--samples", "400"], True, False),
    "stability": (["stability", "examples/paper.toml"], False, False),
    "check-gains-pass": (
        [
            "check-gains",
            "examples/theorem_certified.toml",
            "--sigma-floor",
            "0.2",
            "--no-sensitivity",
        ],
        False,
        False,
    ),
    "check-gains-inconclusive": (
        ["check-gains", "examples/theorem_gains.toml", "--effort", "0.3", "--no-sensitivity"],
        False,
        False,
    ),
    "check-gains-kn": (
        [
            "check-gains",
            "examples/theorem_gains.toml",
            "--kn",
            "0.5",
            "--effort",
            "0.3",
            "--no-sensitivity",
        ],
        False,
        False,
    ),
    "check-gains-workspace": (
        ["check-gains", "--set", "trajectory.amplitude=[0.9,0.4]"],
        False,
        False,
    ),
    "too-long": (["simulate", "--duration", "1e9"], False, False),
}


#: outputs that differ from run to run (the trials of a batch run in parallel), checked by the
#: test suite for their command line only
NOT_REPRODUCIBLE = frozenset({"tune"})


def env() -> dict[str, str]:
    """The environment of the captured commands: 100 columns, no colour, no progress."""
    e = dict(os.environ)
    e.update({"COLUMNS": "100", "NO_COLOR": "1", "TERM": "dumb", "LINES": "50"})
    return e


def robotfb_exe() -> str:
    """The ``robotfb`` of this environment."""
    exe = Path(sys.executable).parent / "robotfb"
    return str(exe) if exe.exists() else (shutil.which("robotfb") or "robotfb")


#: progress lines a command writes to stderr when it is not on a terminal ("tune: 4/80 trials,
#: ETA 196 s"): their timing differs from run to run, so they are not kept
PROGRESS = re.compile(r"^[\w-]+: \d+/\d+ .*ETA .*$\n?", re.M)


def capture(args: list[str], scratch: bool) -> str:
    """``$ robotfb ARGS`` and what it printed."""
    with tempfile.TemporaryDirectory() as tmp:
        cwd = tmp if scratch else str(ROOT)
        p = subprocess.run(
            [robotfb_exe(), *args], cwd=cwd, env=env(), capture_output=True, text=True
        )
    text = p.stdout.rstrip("\n")
    err = PROGRESS.sub("", p.stderr)
    if err.strip():
        text += "\n" + err.rstrip("\n")
    if p.returncode:
        text += f"\n(exit code {p.returncode})"
    return f"$ robotfb {' '.join(args)}\n{text}\n"


def main(names: list[str]) -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    for name in names or list(COMMANDS):
        args, scratch, _ = COMMANDS[name]
        text = capture(args, scratch)
        (OUT / f"{name}.txt").write_text(text, encoding="utf-8")
        print(f"wrote {OUT / name}.txt ({text.count(chr(10))} lines)", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
