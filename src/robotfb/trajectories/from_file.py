"""A desired path read from a file (CSV or NPZ) and interpolated by a C2 cubic spline.

The file holds times ``t`` (s) and task positions ``x`` (task units), one row per point:

- CSV: columns ``t, x_1, ..., x_k`` separated by commas, an optional header line (any first
  line that is not numbers), ``#`` comments;
- NPZ: arrays ``t`` (m,) and ``x`` (m, k).

``k`` is the task's number of coordinates, or, for a pose task (6 coordinates), 3: the position
only, the orientation then held at its initial value. Between the first and the last time the
path is scipy's :class:`~scipy.interpolate.CubicSpline` through the points (C2: position,
velocity and acceleration continuous), with the end conditions ``bc`` (``"clamped"``, the
default: zero velocity at both ends, so a path starts and ends at rest); before the first time
it holds the first point, after the last the last point (zero derivatives). Derivatives up to
the third are the spline's own (piecewise polynomials), higher ones zero.

A sweep, tune or roa task carries the file (:func:`carry`: its path, SHA-256 digest and
content, in ``file_data``), so that a worker in another directory or on another file system, or a
run after the file was moved, reads the same points without opening the file; the content is
checked against its digest.

Refused, with the row named: fewer than :data:`MIN_POINTS` points, a NaN or infinite value,
times that do not increase strictly, a row of the wrong width, and a path that leaves the
robot's workspace (:func:`robotfb.trajectories.base.check_workspace`).
"""

from __future__ import annotations

import base64
import hashlib
import io
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike
from pydantic import BaseModel, ConfigDict, Field

from robotfb.trajectories.base import Array, TrajectoryBase, position_axes

#: fewer points than this are refused (a cubic through fewer is a line or a parabola)
MIN_POINTS = 4
#: files larger than this are refused, bytes
MAX_BYTES = 64 * 2**20
#: more points than this are refused (memory: a CSV's rows are parsed in Python)
MAX_POINTS = 1_000_000
#: more position columns than this are refused (a pose has 6)
MAX_COLUMNS = 16
#: the option that carries the file's (path, SHA-256 hex digest, base64 content): :func:`carry`
CARRY = "file_data"


class FileOptions(BaseModel):
    """A path read from a CSV or NPZ file, interpolated by a C2 cubic spline."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    path: str = Field(..., description="CSV (t, x1, ..., xk per row) or NPZ (arrays t, x) file")
    relative: bool = Field(
        False, description="the file's positions are offsets from the initial task position"
    )
    bc: Literal["clamped", "natural", "not-a-knot"] = Field(
        "clamped",
        description="spline end conditions: clamped (zero velocity at the ends: rest to rest), "
        "natural (zero acceleration) or not-a-knot",
    )
    file_data: tuple[str, str, str] | None = Field(
        None,
        description="(path, SHA-256 hex digest, base64 content) of the file as read when a "
        "sweep, tune or roa task was made (carry); the run uses it instead of opening the "
        "file; not written by robotfb config",
    )


def _read_csv(raw: bytes) -> tuple[Array, Array]:
    rows: list[list[float]] = []
    width = None
    if b"\0" in raw:
        raise ValueError("is not a text file (a NUL byte)")
    with io.StringIO(raw.decode("utf-8-sig")) as f:
        for line_no, line in enumerate(f, 1):
            text = line.split("#", 1)[0].strip()
            if not text:
                continue
            if text.count(",") > MAX_COLUMNS:
                raise ValueError(
                    f"line {line_no}: more than {MAX_COLUMNS} position columns (t, x1, ..., xk)"
                )
            if len(rows) >= MAX_POINTS:
                raise ValueError(f"has more than {MAX_POINTS:,} points")
            cells = [c.strip() for c in text.split(",")]
            try:
                vals = [float(c) for c in cells]
            except ValueError:
                if not rows and width is None:  # a header line
                    width = -1
                    continue
                raise ValueError(f"line {line_no}: not numbers: {text[:60]!r}") from None
            if rows and len(vals) != len(rows[0]):
                raise ValueError(
                    f"line {line_no}: has {len(vals)} columns, the first row {len(rows[0])}"
                )
            rows.append(vals)
    if not rows:
        return np.zeros(0), np.zeros((0, 0))
    data = np.array(rows, float)
    if data.shape[1] < 2:
        raise ValueError("needs a time column and at least one position column")
    return data[:, 0], data[:, 1:]


def _read_npz(raw: bytes) -> tuple[Array, Array]:
    import zipfile

    try:
        z = np.load(io.BytesIO(raw), allow_pickle=False)
    except (zipfile.BadZipFile, ValueError, OSError) as exc:
        raise ValueError(f"is not a readable NPZ file ({type(exc).__name__}: {exc})") from None
    if not isinstance(z, np.lib.npyio.NpzFile):
        raise ValueError("is a single .npy array, not an NPZ file with arrays t and x")
    with z:
        missing = [k for k in ("t", "x") if k not in z.files]
        if missing:
            raise ValueError(f"has no array {missing[0]!r} (arrays: {', '.join(z.files)})")
        for key, limit in (("t", MAX_POINTS), ("x", MAX_POINTS * MAX_COLUMNS)):
            size = _npz_size(z, key)
            if size > limit:
                raise ValueError(f"array {key!r} has {size:,} elements, at most {limit:,}")
        try:
            t, x = np.asarray(z["t"]), np.asarray(z["x"])
        except (zipfile.BadZipFile, ValueError, OSError, EOFError) as exc:
            raise ValueError(f"has an unreadable array ({type(exc).__name__}: {exc})") from None
    if t.ndim != 1:
        raise ValueError(f"t must be one-dimensional (shape {t.shape})")
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2 or x.shape[0] != t.size:
        raise ValueError(f"x must have shape ({t.size}, k) like t (shape {x.shape})")
    if not (np.issubdtype(t.dtype, np.number) and np.issubdtype(x.dtype, np.number)):
        raise ValueError("t and x must be numbers")
    return t.astype(float), x.astype(float)


def _npz_size(z: Any, key: str) -> int:
    """The number of elements array ``key`` of the NPZ ``z`` declares (read from its header,
    before the array is allocated); 0 when the header cannot be read (loading then says why)."""
    import math

    try:
        with z.zip.open(key + ".npy") as f:
            fmt = np.lib.format
            version = fmt.read_magic(f)
            read = fmt.read_array_header_1_0 if version == (1, 0) else fmt.read_array_header_2_0
            shape = read(f)[0]
    except Exception:  # a damaged member: np.load's own error names it
        return 0
    return math.prod(shape)


def read_bytes(path: str | Path) -> bytes:
    """The content of the regular file ``path`` within :data:`MAX_BYTES`.

    Raises
    ------
    ValueError
        No such file, not a regular file, larger than the limit.
    OSError
        It cannot be read.
    """
    p = Path(path).expanduser()
    if not p.is_file():
        raise ValueError("no such file" if not p.exists() else "not a regular file")
    if p.stat().st_size > MAX_BYTES:
        raise ValueError(f"larger than {MAX_BYTES // 2**20} MB")
    with p.open("rb") as f:
        raw = f.read(MAX_BYTES + 1)
    if len(raw) > MAX_BYTES:
        raise ValueError(f"larger than {MAX_BYTES // 2**20} MB")
    return raw


def _carried(path: str | Path, file_data: Any) -> bytes | None:
    """The content ``file_data`` carries for ``path`` (checked against its digest), or None
    when it carries another path or nothing."""
    if file_data is None or str(file_data[0]) != str(path):
        return None
    raw = base64.b64decode(file_data[2].encode("ascii"), validate=True)
    if hashlib.sha256(raw).hexdigest() != file_data[1]:
        raise ValueError("the content carried with the task does not match its SHA-256 digest")
    return raw


def read_path(path: str | Path, file_data: Any = None) -> tuple[Array, Array]:
    """``(t, x)`` of a CSV or NPZ path file, checked (see the module docstring).

    Parameters
    ----------
    path : str or Path
        The file.
    file_data : (str, str, str), optional
        ``(path, SHA-256 hex, base64 content)`` carried with a task (:func:`carry`): when its
        path is ``path``, its content is read instead of the file.

    Raises
    ------
    ValueError
        Naming the file and what is wrong (with the row for bad values).
    """
    p = Path(path).expanduser()
    try:
        raw = _carried(path, file_data)
        if raw is None:
            raw = read_bytes(p)
        if p.suffix.lower() == ".npz":
            t, x = _read_npz(raw)
        else:
            t, x = _read_csv(raw)
        if t.size < MIN_POINTS:
            raise ValueError(f"has {t.size} points, at least {MIN_POINTS} are needed")
        bad = np.argwhere(~np.isfinite(np.column_stack([t, x])))
        if bad.size:
            r, c = bad[0]
            what = "t" if c == 0 else f"x{c}"
            raise ValueError(f"row {r + 1}: {what} is not finite (NaN or infinite)")
        back = np.flatnonzero(np.diff(t) <= 0)
        if back.size:
            r = int(back[0])
            raise ValueError(
                f"row {r + 2}: t = {t[r + 1]:g} s does not increase (row {r + 1}: t = "
                f"{t[r]:g} s); times must increase strictly"
            )
    except (OSError, UnicodeDecodeError, EOFError, MemoryError) as exc:
        raise ValueError(f"path: {p}: cannot read: {type(exc).__name__}: {exc}") from None
    except ValueError as exc:
        raise ValueError(f"path: {p.name}: {exc}") from None
    return t, x


class FileTrajectory(TrajectoryBase):
    """A path from a CSV or NPZ file through a C2 cubic spline."""

    description = "a path from a CSV or NPZ file (t, x), C2 cubic spline (scipy CubicSpline)"
    Options = FileOptions

    def __init__(self, options: FileOptions | None = None, context: Any = None, **kw: Any):
        from scipy.interpolate import CubicSpline

        self.options = o = options if options is not None else FileOptions(**kw)
        self.name = "file"
        x0 = None if context is None else context.x0
        t, x = read_path(o.path, o.file_data)
        n = x.shape[1] if x0 is None else np.size(x0)
        k = x.shape[1]
        if k != n and not (n == 6 and k == position_axes(n)):
            want = f"{n}" if n != 6 else "3 (position) or 6 (pose)"
            raise ValueError(f"path: {Path(o.path).name}: has {k} position columns, the task "
                             f"needs {want}")  # fmt: skip
        if (o.relative or k < n) and x0 is None:
            raise ValueError("needs the robot's initial task position")
        full = np.tile(np.zeros(n) if x0 is None else np.asarray(x0, float), (t.size, 1))
        full[:, :k] = x + (full[:, :k] if o.relative else 0.0)
        self.n = n
        self.x0 = None if x0 is None else np.asarray(x0, float).copy()
        self.t, self.points = t, full
        self._spline = CubicSpline(t, full, axis=0, bc_type=o.bc)
        self._parts = [self._spline.derivative(j) if j else self._spline for j in range(4)]

    def derivatives(self, t: ArrayLike, order: int = 2) -> tuple[Array, ...]:
        """``(x_d, x_d', ..., x_d^(order))`` (any order >= 0; zero beyond the third)."""
        scalar = np.ndim(t) == 0
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        inside = (tt >= self.t[0]) & (tt <= self.t[-1])
        clipped = np.clip(tt, self.t[0], self.t[-1])
        out = []
        for k in range(order + 1):
            if k <= 3:
                val = self._parts[k](clipped).T  # (n, m)
                if k > 0:
                    val = np.where(inside[None, :], val, 0.0)
            else:
                val = np.zeros((self.n, tt.size))
            out.append(np.ascontiguousarray(val[:, 0]) if scalar else np.ascontiguousarray(val))
        return tuple(out)

    def check_workspace(self, model: Any, q0: Array) -> str | None:
        """Why the path leaves ``model``'s workspace from ``q0``, or None (checked at the
        points and between them)."""
        from robotfb.trajectories.base import check_workspace

        mids = 0.5 * (self.t[1:] + self.t[:-1])
        times = np.sort(np.concatenate([self.t, mids]))
        return check_workspace(self, model, q0, times)

    def describe(self) -> dict[str, Any]:
        """Parameters for the settings table."""
        o = self.options
        return {
            "xd(t)": f"cubic spline (C2, {o.bc} ends) through the file's points",
            "file": str(Path(o.path).expanduser().resolve()),
            "points": int(self.t.size),
            "t range [s]": [float(self.t[0]), float(self.t[-1])],
            "relative to x0": o.relative,
        }


def carry(data: dict[str, Any]) -> dict[str, Any]:
    """``data`` whose ``[trajectory]``, when it is a file trajectory (its Options take
    :data:`CARRY`), carries the file's ``(path, SHA-256, base64 content)``: a task made of it
    runs without the file (a worker elsewhere, the file moved). A file that cannot be read is
    not carried (the build then names what is wrong with it). Idempotent; ``data`` is not
    modified."""
    tr = data.get("trajectory")
    if not isinstance(tr, dict) or not isinstance(tr.get("path"), str):
        return data
    try:
        from robotfb import registry

        cls = registry.trajectories.load(tr.get("name", "paper"))
    except Exception:  # an unknown trajectory is reported when the run is built
        return data
    if CARRY not in getattr(getattr(cls, "Options", None), "model_fields", {}):
        return data
    old = tr.get(CARRY)
    if isinstance(old, list | tuple) and len(old) == 3 and old[0] == tr["path"]:
        return data
    try:
        raw = read_bytes(tr["path"])
    except (OSError, ValueError):
        return data
    digest = hashlib.sha256(raw).hexdigest()
    carried = (tr["path"], digest, base64.b64encode(raw).decode("ascii"))
    return {**data, "trajectory": {**tr, CARRY: carried}}
