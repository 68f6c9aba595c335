"""The hostile-input corpus (tests/hostile/cases.toml) through Typer's CliRunner.

Each case names the command line, the files it needs, the expected exit code and a fragment of
the message. Every case also checks what must never happen: an exception escaping, a traceback
(unless ``--debug``), a warning, output on file descriptor 2 behind Python's back (C++ chatter of
the URDF parser), a stderr line longer than 500 characters.
"""

from __future__ import annotations

import errno
import os
import string
import threading
import time
import tomllib
import warnings
from pathlib import Path

import pytest
from typer.testing import CliRunner

from robotfb.cli import app

HERE = Path(__file__).parent / "hostile"
EXAMPLES = Path(__file__).parent.parent / "examples"
CORPUS = tomllib.loads((HERE / "cases.toml").read_text(encoding="utf-8"))
#: round 3 (issue 25): --set controller.*, [plant], trajectory files, warmup, stability, report,
#: animate, compare --controller
ROUND3 = tomllib.loads((HERE / "round3.toml").read_text(encoding="utf-8"))["case"]
#: round 4 (issue 25): --dpi, --jobs, --seeds, stability's spans, roa's widths and tolerance,
#: sweep's windows, --vary's empty and repeated values, tune's objectives, studies and foreign
#: databases, FIFOs as inputs and outputs, Ctrl-C where a command has nothing to keep
ROUND4 = tomllib.loads((HERE / "round4.toml").read_text(encoding="utf-8"))["case"]
#: round 5 (issue 25): every command's options at their bounds, outputs that are inputs or
#: each other, saved runs' sidecars and time columns, --vary values, seeds past 2**63 - 1,
#: options that do nothing without another, Ctrl-C at other places of each command
ROUND5 = tomllib.loads((HERE / "round5.toml").read_text(encoding="utf-8"))["case"]
CASES = CORPUS["case"] + ROUND3 + ROUND4 + ROUND5
#: the short run that ``saved_run`` cases save (made once)
_RUN: list = []
TEMPLATE = string.Template((HERE / "arm.urdf.tmpl").read_text(encoding="utf-8"))
#: library deprecation noise is not the program warning the user
IGNORED_WARNINGS = (DeprecationWarning, PendingDeprecationWarning, ImportWarning)

ARM_CONFIG = """[robot]
name = "urdf"
path = "{arm}"
frame = "tool"
task = "planar"
axes = "xz"
{defaults}
{robot_extra}
[trajectory]
name = "paper"
[initial]
observer_init = "given"
{initial_extra}
[simulation]
duration = 0.05
{cfg_extra}
"""


def _fill(text: str, places: dict[str, str]) -> str:
    for key, value in places.items():
        text = text.replace("{" + key + "}", value)
    return text


def _unblock_fifos(paths: list[Path]) -> None:
    """For running the corpus against code that opens FIFOs (the count before the fixes):
    after 2 s, give a blocked reader an end of file and a blocked writer a reader."""
    time.sleep(2.0)
    for p in paths:
        for _ in range(50):
            try:
                os.close(os.open(p, os.O_WRONLY | os.O_NONBLOCK))
                break
            except OSError:
                pass
            try:
                fd = os.open(p, os.O_RDONLY | os.O_NONBLOCK)
                end = time.monotonic() + 10
                while time.monotonic() < end:
                    try:
                        os.read(fd, 1 << 16)
                    except BlockingIOError:
                        time.sleep(0.05)
                os.close(fd)
                break
            except OSError:
                time.sleep(0.1)


def _prepare(case: dict, d: Path) -> dict[str, str]:
    big = "x" * int(case.get("big", 0))
    places = {
        "dir": str(d),
        "cfg": str(d / "cfg.toml"),
        "arm": str(d / "arm.urdf"),
        "armcfg": str(d / "arm.toml"),
        "examples": str(EXAMPLES.resolve()),
        "big": big,
    }
    for name in case.get("mkdir", []):
        (d / name).mkdir(parents=True)
    for name in case.get("touch", []):
        (d / name).write_text("")
    for name, size in case.get("sparse", {}).items():  # a large file that takes no disk space
        with open(d / name, "wb") as f:
            f.truncate(int(size))
    fifos = [d / name for name in case.get("fifo", [])]
    for p in fifos:
        os.mkfifo(p)
    if fifos and os.environ.get("HOSTILE_UNBLOCK_FIFOS"):
        threading.Thread(target=_unblock_fifos, args=(fifos,), daemon=True).start()
    if "urdf" in case or "urdf_raw" in case:
        if "urdf_raw" in case:
            text = case["urdf_raw"]
        else:
            values = {**CORPUS["urdf_defaults"], **case["urdf"]}
            text = TEMPLATE.substitute({k: _fill(v, places) for k, v in values.items()})
        (d / "arm.urdf").write_text(text, encoding="utf-8")
        extra = case.get("robot_extra", "")
        given = {line.split("=")[0].strip() for line in extra.splitlines() if "=" in line}
        defaults = {"gravity": "gravity = [0.0, 0.0, -9.8]", "q0": "q0 = [0.4, 0.4]"}
        if case.get("no_q0"):
            del defaults["q0"]
        arm = ARM_CONFIG.format(
            arm=str(d / "arm.urdf"),
            defaults="\n".join(v for k, v in defaults.items() if k not in given),
            robot_extra=case.get("robot_extra", ""),
            initial_extra=case.get("initial_extra", ""),
            cfg_extra=case.get("cfg_extra", ""),
        )
        (d / "arm.toml").write_text(arm, encoding="utf-8")
    if "config" in case:
        text = _fill(case["config"], places)
        target = d / case.get("config_name", "cfg.toml")
        if case.get("encoding"):
            target.write_bytes(text.encode(case["encoding"]))
        else:
            target.write_bytes((b"\xef\xbb\xbf" if case.get("bom") else b"") + text.encode())
    for name, text in case.get("write", {}).items():  # more text files
        (d / name).write_text(_fill(text, places), encoding="utf-8")
    for name, arrays in case.get("npz", {}).items():  # NPZ files of the given arrays
        import numpy as np

        np.savez(d / name, **{k: np.array(v) for k, v in arrays.items()})
    for name, size in case.get("truncate", {}).items():  # cut a file written above
        with open(d / name, "r+b") as f:
            f.truncate(int(size))
    for name, target in case.get("symlink", {}).items():
        (d / name).symlink_to(d / target)
    if "saved_run" in case:  # a short run saved by the library, in the named format
        if not _RUN:
            from robotfb import simulate

            _RUN.append(simulate({"simulation": {"duration": 0.05}}))
        _RUN[0].save(d / case["saved_run"])
    for name, sql in case.get("sqlite", {}).items():  # another program's SQLite database
        import sqlite3

        con = sqlite3.connect(d / name)
        con.executescript(sql)
        con.commit()
        con.close()
    _after(case, d, places)
    return places


def _after(case: dict, d: Path, places: dict[str, str]) -> None:
    """Round 5's edits of the files made above (a saved run, a database): ``then_write``
    (text), ``then_replace`` ({NAME = [OLD, NEW]} in a text file), ``then_truncate``
    ({NAME = SIZE}), ``then_delete`` ([NAME]), ``then_chmod`` ({NAME = MODE})."""
    for name, text in case.get("then_write", {}).items():
        (d / name).write_text(_fill(text, places), encoding="utf-8")
    for name, (old, new) in case.get("then_replace", {}).items():
        text = (d / name).read_text(encoding="utf-8")
        assert old in text, (name, old)
        (d / name).write_text(text.replace(old, new, 1), encoding="utf-8")
    for name, size in case.get("then_truncate", {}).items():
        with open(d / name, "r+b") as f:
            f.truncate(int(size))
    for name in case.get("then_delete", []):
        (d / name).unlink()
    for name, mode in case.get("then_chmod", {}).items():
        os.chmod(d / name, int(mode, 8))


def _fault(case: dict, monkeypatch: pytest.MonkeyPatch) -> None:
    def full_disk(*args: object, **kwargs: object) -> None:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    fault = case.get("fault")
    if fault == "save-enospc":
        from robotfb.sim.result import SimResult

        monkeypatch.setattr(SimResult, "save", full_disk)
    elif fault == "plot-enospc":
        import robotfb.plots

        monkeypatch.setattr(robotfb.plots, "plot_run", full_disk)
    elif fault == "compare-plot-enospc":
        import robotfb.analysis.compare

        monkeypatch.setattr(robotfb.analysis.compare, "plot_compare", full_disk)
    elif fault == "interrupt":  # a Ctrl-C while that function runs
        import importlib

        module, name = case["fault_at"].split(":")

        def interrupted(*args: object, **kwargs: object) -> None:
            raise KeyboardInterrupt

        monkeypatch.setattr(importlib.import_module(module), name, interrupted)
    elif fault is not None:
        raise AssertionError(f"unknown fault {fault!r}")


def test_corpus_is_large_and_classified():
    assert len(CASES) >= 150 and len(ROUND3) >= 80 and len(ROUND4) >= 100
    assert len(ROUND5) >= 100
    ids = [c["id"] for c in CASES]
    assert len(ids) == len(set(ids))
    for c in CASES:
        assert {"id", "class", "args", "exit"} <= set(c), c["id"]


@pytest.mark.parametrize("case", CASES, ids=[c["id"] for c in CASES])
def test_hostile(case, tmp_path, monkeypatch, capfd):
    places = _prepare(case, tmp_path)
    _fault(case, monkeypatch)
    if "cwd" in case:
        monkeypatch.chdir(_fill(case["cwd"], places))
    args = [_fill(a, places) for a in case["args"]]
    capfd.readouterr()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        r = CliRunner().invoke(app, args)
    fd = capfd.readouterr()
    out, err = r.stdout, r.stderr
    brief = f"exit {r.exit_code}\nstdout: {out[-2000:]}\nstderr: {err[-2000:]}"
    assert r.exception is None or isinstance(r.exception, SystemExit), (
        f"{type(r.exception).__name__}: {r.exception}"
    )
    assert r.exit_code == case["exit"], brief
    if case.get("traceback"):
        assert "Traceback (most recent call last)" in err, brief
    else:
        assert "Traceback" not in out + err, brief
        if case["exit"] == 2 and "Usage:" not in err:
            assert err.startswith("error:"), brief
            assert max(len(line) for line in err.splitlines()) <= 500, brief
    shown = [w for w in caught if not issubclass(w.category, IGNORED_WARNINGS)]
    assert not shown, [f"{w.category.__name__}: {w.message} ({w.filename})" for w in shown]
    assert fd.err == "", f"written to fd 2 behind Python's back: {fd.err[:500]}"
    if "stderr" in case:
        assert _fill(case["stderr"], places) in err, brief
    if "stdout" in case:
        assert _fill(case["stdout"], places) in out, brief
    for name in case.get("files", []):
        assert (tmp_path / name).is_file(), name
    for name in case.get("absent", []):
        assert not (tmp_path / name).exists(), name
