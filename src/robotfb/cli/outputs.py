"""Output files of a command (``--save``, ``--plot``): checked before the run, written after it.

Rules: the name must end in one of the accepted suffixes (compared case-insensitively, and the
file written is exactly the name given); the target must not be a directory or another non-regular
file; its directory must exist (it is not created) and accept a new file (tried by creating and
removing a temporary file there). Any failure is an input error (exit 2) before the run. If
writing still fails afterwards (a full disk), the results are printed, the other files are
written, and one line names the file that failed (exit 1).
"""

from __future__ import annotations

import os
import stat
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from robotfb.errors import RobotfbError


def check_plot(path: Path, suffixes: tuple[str, ...]) -> None:
    """:func:`check_output` for ``--plot``, and matplotlib imported now (with its Agg backend):
    the import (about 0.6 s on a quiet machine) is then not paid after a Ctrl-C, when the
    figure the user asked for is drawn from what has run, so that the command exits sooner."""
    check_output(path, "--plot", suffixes)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot


def check_input(path: Path, what: str) -> None:
    """Refuse an input file that is missing, a directory or not a regular file (a FIFO would
    block the read), naming it and what was expected (``what``: "saved run").

    Raises
    ------
    RobotfbError
        ``"PATH: why"``.
    """
    if path.is_dir():
        raise RobotfbError(f"{path}: is a directory, not a {what}")
    if path.exists() and not path.is_file():
        raise RobotfbError(f"{path}: is a FIFO, socket or device, not a regular file")
    if not path.is_file():
        raise RobotfbError(f"{path}: no such {what}")


def check_output(path: Path, flag: str, suffixes: tuple[str, ...]) -> None:
    """Refuse an output path that cannot be written, before anything runs.

    Parameters
    ----------
    path : Path
        The file named on the command line.
    flag : str
        The option that named it (``--save``), for the message.
    suffixes : tuple of str
        Accepted suffixes, lower case with the dot (``(".csv", ".npz")``).

    Raises
    ------
    RobotfbError
        ``"--save PATH: why"``.
    """
    where = f"{flag} {path}"
    if path.suffix.lower() not in suffixes:
        raise RobotfbError(f"{where}: the file must end in {' or '.join(suffixes)}")
    try:
        st = path.stat()
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise RobotfbError(f"{where}: cannot be written ({exc.strerror or exc})") from None
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise RobotfbError(f"{where}: is a directory; name a file in it")
    if st is not None and not stat.S_ISREG(st.st_mode):
        raise RobotfbError(f"{where}: exists and is not a regular file")
    parent = path.parent
    if not parent.is_dir():
        what = "does not exist" if not parent.exists() else "is not a directory"
        raise RobotfbError(f"{where}: the directory {parent} {what}")
    try:
        fd, probe = tempfile.mkstemp(dir=parent, prefix=".robotfb-write-check-")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        reason = exc.strerror or str(exc)
        raise RobotfbError(f"{where}: cannot write in {parent} ({reason})") from None
    if st is not None and not os.access(path, os.W_OK):
        raise RobotfbError(f"{where}: the file exists and is read-only")


def _same(a: Path, b: Path) -> bool:
    """``a`` and ``b`` name one file: the same absolute path, or one existing file (a link)."""
    if os.path.abspath(a) == os.path.abspath(b):
        return True
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def read_paths(data: object, config: Path | None = None) -> list[Path]:
    """The files a run configuration reads: its ``config`` file and every ``path`` value in
    its sections (``[robot] path``, ``[trajectory] path``), relative ones taken from the
    configuration's directory and from the working directory."""
    found = [config] if config is not None else []
    stack = [data]
    while stack:
        v = stack.pop()
        if isinstance(v, dict):
            for k, x in v.items():
                if k == "path" and isinstance(x, str) and x.strip():
                    found.append(Path(x).expanduser())
                    if config is not None and not Path(x).is_absolute():
                        found.append(config.parent / x)
                elif isinstance(x, dict):
                    stack.append(x)
    return found


def check_apart(outputs: dict[str, Path | None], inputs: list[Path]) -> None:
    """Refuse two outputs naming one file (the second would replace the first) and an output
    naming a file the command reads (the input would be destroyed), before anything runs.

    Parameters
    ----------
    outputs : dict
        Option (``--save``) -> the file it names (None: not given). A ``--save`` of a ``.csv``
        also writes its ``.json`` sidecar, checked too.
    inputs : list of Path
        The files the command reads (:func:`read_paths`, a saved run, a study's database).

    Raises
    ------
    RobotfbError
        ``"--plot PATH: ..."`` naming both options or the input.
    """
    from robotfb.runfile import written_files

    named: list[tuple[str, Path]] = []
    for flag, path in outputs.items():
        if path is None:
            continue
        files = written_files(path) if flag == "--save" else [path]
        for f in files:
            for other, g in named:
                if _same(f, g):
                    raise RobotfbError(
                        f"{flag} {path}: {other} writes {g} too; give each output its own file"
                    )
            for src in inputs:
                if _same(f, src):
                    raise RobotfbError(
                        f"{flag} {path}: is {src}, a file this command reads; writing it would "
                        "destroy it (choose another file)"
                    )
            named.append((flag, f))


@dataclass
class Outputs:
    """Files to write after a run: each written independently of the others' failures."""

    written: list[str] = field(default_factory=list)
    failed: list[str] = field(default_factory=list)

    def write(self, flag: str, path: Path, writer: Callable[[], object]) -> None:
        """Call ``writer``; record the file written or one line saying why it failed."""
        try:
            result = writer()
        except (OSError, ValueError, RuntimeError) as exc:
            lines = str(exc).strip().splitlines() or [type(exc).__name__]
            reason = getattr(exc, "strerror", None) or lines[0]
            self.failed.append(f"{flag} {path}: could not be written ({reason})")
            return
        if isinstance(result, list | tuple):  # a file and its sidecar
            self.written += [str(x) for x in result]
        else:
            self.written.append(str(result if result is not None else path))


def quantization_hint(setup: object, res: object) -> str | None:
    """A hint when a run stopped as singular because the encoder's quantization rounds q(0)
    to a singular configuration (checked: the rounded reading's cond(J) exceeds the rule)."""
    import numpy as np

    cause = res.stop_cause or ""  # type: ignore[attr-defined]
    delta = setup.blocks.sensor.delta  # type: ignore[attr-defined]
    stop_time = res.stop_time  # type: ignore[attr-defined]
    dt = setup.config.simulation.dt  # type: ignore[attr-defined]
    if not delta or "singular" not in cause or stop_time is None or stop_time > dt:
        return None  # only a stop at the first samples comes from the reading of q(0)
    q0 = np.asarray(setup.initial.q0, float)  # type: ignore[attr-defined]
    q_read = delta * np.round(q0 / delta)
    from robotfb.robots.linalg import singularity

    try:
        _, J = setup.blocks.model.kinematics(q_read)  # type: ignore[attr-defined]
    except (np.linalg.LinAlgError, ValueError):
        return None
    if singularity(J, setup.config.stop.max_condition) is None:  # type: ignore[attr-defined]
        return None
    counts = setup.blocks.sensor.counts_per_rev  # type: ignore[attr-defined]
    return (
        f"hint: the encoder resolution is the cause: {counts} counts/rev (quantum {delta:.4g} "
        f"rad) read q(0) = {np.round(q0, 6).tolist()} as {np.round(q_read, 6).tolist()}, where J "
        "is singular; use more counts (--counts)"
    )
