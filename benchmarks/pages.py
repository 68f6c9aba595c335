"""The pages of docs/report.md: a 3-D view and a report of the paper run, a UR5 run, a sweep and
a comparison, each made with the command line, timed, checked in headless Chromium and
screenshotted into docs/img/; sizes, times and checks go to benchmarks/results_pages.json.

usage: uv run python benchmarks/pages.py [WORKDIR]   (needs /usr/bin/chromium and playwright)
"""

from __future__ import annotations

import json
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
IMG = ROOT / "docs" / "img"


def robotfb(*args: str) -> float:
    """Run ``robotfb ARGS``; returns the wall time, s."""
    t0 = time.perf_counter()
    subprocess.run(["robotfb", *args], check=True, capture_output=True, text=True)
    return time.perf_counter() - t0


def crop(png: Path, height: int) -> None:
    """Keep the top ``height`` pixels of a screenshot."""
    from PIL import Image

    img = Image.open(png)
    if img.height > height:
        img.crop((0, 0, img.width, height)).save(png, optimize=True)


def main() -> None:
    from robotfb.view.browser import check_page

    work = Path(sys.argv[1] if len(sys.argv) > 1 else tempfile.mkdtemp(prefix="pages-"))
    work.mkdir(parents=True, exist_ok=True)
    IMG.mkdir(parents=True, exist_ok=True)
    out: dict = {"machine": platform.platform(), "pages": {}}
    steps = {
        "paper": ["simulate", "--save", str(work / "paper.npz"), "-q",
                  "--plot", str(IMG / "fig_run_paper.png")],
        "ur5": ["simulate", "--robot", "ur5", "--save", str(work / "ur5.npz"), "-q",
                "--plot", str(IMG / "fig_run_ur5.png")],
        "sweep": ["sweep", "--vary", "gains.Kc=5,10,20,40", "--vary", "gains.Ko1=20,40,80,160",
                  "--duration", "10", "--out", str(work / "sweep.csv"), "--jobs", "1"],
    }  # fmt: skip
    for name, args in steps.items():
        out["pages"][name] = {"command": "robotfb " + " ".join(args), "seconds": robotfb(*args)}
    t0 = time.perf_counter()
    doc = subprocess.run(
        ["robotfb", "compare", "--all", "--noise", "1e-4", "--seeds", "3", "--duration", "10",
         "--json", "--plot", str(IMG / "fig_compare.png")],
        check=True, capture_output=True, text=True,
    ).stdout  # fmt: skip
    (work / "compare.json").write_text(doc)
    out["pages"]["compare"] = {
        "command": "robotfb compare --all --noise 1e-4 --seeds 3 --duration 10 --json",
        "seconds": time.perf_counter() - t0,
    }
    for name, src in [("paper", "paper.npz"), ("ur5", "ur5.npz")]:
        page = work / f"{name}_view.html"
        secs = robotfb("animate", str(work / src), "-o", str(page))
        shot = IMG / f"view_{name}.png"
        seen = check_page(page, shot)
        out["pages"][name]["animate"] = {
            "seconds": secs, "bytes": page.stat().st_size, "check": vars(seen),
        }  # fmt: skip
    for name, src in [("paper", "paper.npz"), ("ur5", "ur5.npz"), ("sweep", "sweep.csv"),
                      ("compare", "compare.json")]:  # fmt: skip
        page = work / f"{name}_report.html"
        secs = robotfb("report", str(work / src), "-o", str(page))
        shot = IMG / f"report_{name}.png"
        seen = check_page(page, shot, full_page=True)
        crop(shot, 2200)
        out["pages"][name]["report"] = {
            "seconds": secs, "bytes": page.stat().st_size, "check": vars(seen),
        }  # fmt: skip
    dest = ROOT / "benchmarks" / "results_pages.json"
    dest.write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
