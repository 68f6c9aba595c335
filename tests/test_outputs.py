"""Output-file checks and writes of the CLI (robotfb.cli.outputs)."""

from __future__ import annotations

import errno
import os

import numpy as np
import pytest

from robotfb.cli.outputs import Outputs, check_output, check_plot, quantization_hint
from robotfb.errors import RobotfbError

SUFFIXES = (".csv", ".npz")


def test_good_paths_pass(tmp_path):
    check_output(tmp_path / "run.csv", "--save", SUFFIXES)
    check_output(tmp_path / "run.NPZ", "--save", SUFFIXES)
    (tmp_path / "old.csv").write_text("x")
    check_output(tmp_path / "old.csv", "--save", SUFFIXES)  # overwriting a file is fine
    assert sorted(p.name for p in tmp_path.iterdir()) == ["old.csv"]  # the probe is removed


@pytest.mark.parametrize(
    ("name", "message"),
    [
        ("run.txt", "must end in .csv or .npz"),
        ("dir.csv", "is a directory"),
        ("missing/run.csv", "does not exist"),
        ("file/run.csv", "Not a directory"),
        ("fifo.csv", "not a regular file"),
    ],
)
def test_bad_paths_refused(tmp_path, name, message):
    (tmp_path / "dir.csv").mkdir()
    (tmp_path / "file").write_text("")
    os.mkfifo(tmp_path / "fifo.csv")
    with pytest.raises(RobotfbError, match=message) as exc:
        check_output(tmp_path / name, "--save", SUFFIXES)
    assert str(exc.value).startswith(f"--save {tmp_path / name}: ")


def test_unwritable_place_refused():
    with pytest.raises(RobotfbError, match="cannot write in /proc"):
        check_output(__import__("pathlib").Path("/proc/robotfb-test.csv"), "--save", SUFFIXES)


def test_outputs_keep_going(tmp_path):
    files = Outputs()

    def full() -> None:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    files.write("--save", tmp_path / "a.csv", full)
    files.write("--plot", tmp_path / "b.png", lambda: tmp_path / "b.png")
    assert files.failed == [
        f"--save {tmp_path / 'a.csv'}: could not be written (No space left on device)"
    ]
    assert files.written == [str(tmp_path / "b.png")]


def test_quantization_hint_only_when_the_reading_is_singular():
    from robotfb.config import parse_config
    from robotfb.sim.build import build
    from robotfb.sim.result import SimResult

    def result(cause: str, t: float = 0.0) -> SimResult:
        z = np.zeros((1, 2))
        return SimResult(
            np.zeros(1), z, z, z, z, z, z, z, z, completed=False, stop_time=t, stop_cause=cause
        )

    coarse = build(parse_config({"sensing": {"counts_per_rev": 4}}))
    hint = quantization_hint(coarse, result("Jacobian near singular: cond(J) = inf"))
    assert hint is not None and "4 counts/rev" in hint and "[0.0, 0.0]" in hint
    assert quantization_hint(coarse, result("state beyond the bound")) is None
    assert quantization_hint(coarse, result("Jacobian near singular", t=3.0)) is None
    fine = build(parse_config({"sensing": {"counts_per_rev": 4096}}))
    assert quantization_hint(fine, result("Jacobian near singular")) is None


def test_check_plot_refuses_like_check_output_and_loads_matplotlib(tmp_path):
    """--plot is checked as any output, naming the flag; once it passes, matplotlib is loaded
    (Agg), so that a Ctrl-C later pays only for drawing the figure (a fresh process: nothing
    else has imported matplotlib there)."""
    import subprocess
    import sys

    with pytest.raises(RobotfbError, match=r"^--plot .*x\.txt: the file must end in \.png"):
        check_plot(tmp_path / "x.txt", (".png",))
    code = (
        "import sys; from pathlib import Path; from robotfb.cli.outputs import check_plot; "
        "before = 'matplotlib.pyplot' in sys.modules; "
        f"check_plot(Path({str(tmp_path / 'x.png')!r}), ('.png',)); "
        "import matplotlib; print(before, 'matplotlib.pyplot' in sys.modules, "
        "matplotlib.get_backend().lower())"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "True", "agg"]
