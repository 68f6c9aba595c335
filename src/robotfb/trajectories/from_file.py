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

Refused, with the row named: fewer than :data:`MIN_POINTS` points, a NaN or infinite value,
times that do not increase strictly, a row of the wrong width, and a path that leaves the
robot's workspace (:func:`robotfb.trajectories.base.check_workspace`).
"""

from __future__ import annotations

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


def _read_csv(path: Path) -> tuple[Array, Array]:
    rows: list[list[float]] = []
    width = None
    with path.open(encoding="utf-8-sig") as f:
        for line_no, line in enumerate(f, 1):
            text = line.split("#", 1)[0].strip()
            if not text:
                continue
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


def _read_npz(path: Path) -> tuple[Array, Array]:
    with np.load(path, allow_pickle=False) as z:
        missing = [k for k in ("t", "x") if k not in z.files]
        if missing:
            raise ValueError(f"has no array {missing[0]!r} (arrays: {', '.join(z.files)})")
        t, x = np.asarray(z["t"]), np.asarray(z["x"])
    if t.ndim != 1:
        raise ValueError(f"t must be one-dimensional (shape {t.shape})")
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2 or x.shape[0] != t.size:
        raise ValueError(f"x must have shape ({t.size}, k) like t (shape {x.shape})")
    if not (np.issubdtype(t.dtype, np.number) and np.issubdtype(x.dtype, np.number)):
        raise ValueError("t and x must be numbers")
    return t.astype(float), x.astype(float)


def read_path(path: str | Path) -> tuple[Array, Array]:
    """``(t, x)`` of a CSV or NPZ path file, checked (see the module docstring).

    Raises
    ------
    ValueError
        Naming the file and what is wrong (with the row for bad values).
    """
    p = Path(path).expanduser()
    try:
        if not p.is_file():
            raise ValueError("no such file" if not p.exists() else "not a regular file")
        if p.stat().st_size > MAX_BYTES:
            raise ValueError(f"larger than {MAX_BYTES // 2**20} MB")
        if p.suffix.lower() == ".npz":
            t, x = _read_npz(p)
        else:
            t, x = _read_csv(p)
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
    except (OSError, UnicodeDecodeError, EOFError) as exc:
        raise ValueError(f"path: {p}: cannot read: {exc}") from None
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
        t, x = read_path(o.path)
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
