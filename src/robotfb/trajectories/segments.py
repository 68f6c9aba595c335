"""Reaching motions: point to point with a quintic (minimum-jerk) time law, rest to rest, and a
sequence of such segments through waypoints with dwell times.

A segment from ``A`` to ``B`` over ``T`` seconds starting at ``t_s`` is::

    x_d(t) = A + (B - A) s(tau),   tau = (t - t_s) / T  clipped to [0, 1],
    s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5

the minimum-jerk time law (Flash and Hogan, 1985): ``s(0) = 0``, ``s(1) = 1`` and ``s'``,
``s''`` vanish at both ends, so the motion starts and ends at rest with zero acceleration
(``x_d`` is C2 in time; the third derivative jumps by ``60 (B - A) / T^3`` at the ends). Its
time derivatives are ``(B - A) s^(k)(tau) / T^k`` with (closed forms, in :func:`time_law`)::

    s'    = 30 tau^2 (1 - tau)^2          s'''  = 60 (1 - 6 tau + 6 tau^2)
    s''   = 60 tau (1 - tau) (1 - 2 tau)  s'''' = 360 (2 tau - 1),  s^(5) = 720

A sequence of waypoints ``P_1 .. P_N`` from the initial task position ``P_0 = x0`` runs segment
``i`` (``P_{i-1} -> P_i`` over ``durations[i]``) and then holds ``P_i`` for ``dwell[i]``. For a
pose task (6 coordinates) points of 3 values move the position and hold the orientation at its
initial value; points of 6 values set both (orientation as the robot's task coordinates).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from pydantic import BaseModel, ConfigDict, Field, field_validator

from robotfb.trajectories.base import Array, TrajectoryBase, position_axes


def time_law(tau: Array, k: int) -> Array:
    """``d^k s / d tau^k`` of the quintic ``s = 10 tau^3 - 15 tau^4 + 6 tau^5`` on the open
    interval ``0 < tau < 1``; outside it ``s`` is 0 (before) or 1 (after) and every derivative
    is 0."""
    t = np.asarray(tau, float)
    inside = (t > 0.0) & (t < 1.0)
    if k == 0:
        val = t**3 * (10.0 - 15.0 * t + 6.0 * t**2)
        return np.where(inside, val, np.where(t >= 1.0, 1.0, 0.0))
    if k == 1:
        val = 30.0 * t**2 * (1.0 - t) ** 2
    elif k == 2:
        val = 60.0 * t * (1.0 - t) * (1.0 - 2.0 * t)
    elif k == 3:
        val = 60.0 * (1.0 - 6.0 * t + 6.0 * t**2)
    elif k == 4:
        val = 360.0 * (2.0 * t - 1.0)
    elif k == 5:
        val = np.full_like(t, 720.0)
    else:
        val = np.zeros_like(t)
    return np.where(inside, val, 0.0)


def _durations(value: float | tuple[float, ...], count: int, what: str) -> Array:
    vals = np.atleast_1d(np.asarray(value, float))
    if vals.size == 1:
        vals = np.full(count, float(vals[0]))
    if vals.size != count:
        raise ValueError(f"{what}: has {vals.size} values for {count} waypoints")
    return vals


class _Segments(TrajectoryBase):
    """Piecewise quintic rest-to-rest segments (``starts``, ``lengths`` in s; ``A``, ``B``
    their end points, (N, n))."""

    def _setup(self, x0: Array | None, points: Array, relative: bool, T: Array, dwell: Array,
               start: float) -> None:  # fmt: skip
        if x0 is None:
            raise ValueError(f"trajectory {self.name!r} needs the robot's initial task position")
        self.x0 = np.asarray(x0, float).copy()
        self.n = n = self.x0.size
        p = position_axes(n)
        pts = np.asarray(points, float)
        if pts.ndim != 2 or pts.shape[1] not in (p, n):
            size = "" if pts.ndim != 2 else f" of {pts.shape[1]} values"
            want = f"{p}" if p == n else f"{p} (position) or {n} (pose)"
            raise ValueError(f"points{size}: each point needs {want} task coordinates")
        full = np.tile(self.x0, (len(pts), 1))
        full[:, : pts.shape[1]] = pts + (full[:, : pts.shape[1]] if relative else 0.0)
        self.B = full
        self.A = np.vstack([self.x0, full[:-1]])
        self.lengths = T
        self.starts = start + np.concatenate([[0.0], np.cumsum(T + dwell)[:-1]])
        #: when the motion ends (the last segment reaches its point), s
        self.t_end = float(self.starts[-1] + T[-1])

    def derivatives(self, t: ArrayLike, order: int = 2) -> tuple[Array, ...]:
        """``(x_d, x_d', ..., x_d^(order))`` (any order >= 0): task units, per s^k."""
        scalar = np.ndim(t) == 0
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        seg = np.clip(np.searchsorted(self.starts, tt, side="right") - 1, 0, None)
        T = self.lengths[seg]
        tau = (tt - self.starts[seg]) / T
        delta = (self.B - self.A)[seg].T  # (n, m)
        out = []
        for k in range(order + 1):
            val = delta * (time_law(tau, k) / T**k)[None, :]
            if k == 0:
                val = val + self.A[seg].T
            out.append(val[:, 0] if scalar else val)
        return tuple(out)

    def samples(self) -> Array:
        """Times at which :func:`robotfb.trajectories.base.check_workspace` checks the path:
        20 per segment, s."""
        pairs = zip(self.starts, self.lengths, strict=True)
        return np.concatenate([s + np.linspace(0.0, T, 21)[1:] for s, T in pairs])

    def check_workspace(self, model: Any, q0: Array) -> str | None:
        """Why the motion leaves ``model``'s workspace from ``q0``, or None."""
        from robotfb.trajectories.base import check_workspace

        return check_workspace(self, model, q0, self.samples())


class ReachOptions(BaseModel):
    """Point to point, rest to rest, with the quintic time law."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    target: tuple[float, ...] = Field(
        (-0.1, -0.1, -0.1),
        description="the point to reach: an offset from the initial task position (relative = "
        "true) or a task position, m; the first 2 or 3 values are used for a planar or "
        "spatial position (6 values: a full pose)",
    )
    relative: bool = Field(True, description="target is an offset from the initial position")
    duration: float = Field(2.0, gt=0, description="time of the motion T, s")
    start: float = Field(0.0, ge=0, description="time at rest before the motion starts, s")


class ReachTrajectory(_Segments):
    """Point to point from the initial task position, quintic (minimum-jerk) time law."""

    description = "point to point from the initial position, quintic (minimum-jerk) rest to rest"
    Options = ReachOptions

    def __init__(self, options: ReachOptions | None = None, context: Any = None, **kw: Any):
        self.options = o = options if options is not None else ReachOptions(**kw)
        self.name = "reach"
        x0 = None if context is None else context.x0
        n = 0 if x0 is None else np.size(x0)
        p = position_axes(n) if n else len(o.target)
        target = o.target if len(o.target) == n else o.target[:p]
        if len(target) < p:
            raise ValueError(f"target: has {len(o.target)} values, the task needs {p}")
        self._setup(x0, np.array([target]), o.relative, np.array([o.duration]), np.zeros(1),
                    o.start)  # fmt: skip

    def describe(self) -> dict[str, Any]:
        """Parameters for the settings table."""
        o = self.options
        return {
            "xd(t)": "x0 + (xT - x0) s((t - start) / T), s = 10 tau^3 - 15 tau^4 + 6 tau^5",
            "x0 [task units]": self.x0.round(9).tolist(),
            "xT [task units]": self.B[0].round(9).tolist(),
            "T [s]": o.duration,
            "start [s]": o.start,
        }


class WaypointsOptions(BaseModel):
    """Quintic rest-to-rest segments through waypoints, with a dwell at each."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    points: tuple[tuple[float, ...], ...] = Field(
        ((-0.1, 0.0, 0.0), (-0.1, -0.1, 0.0), (0.0, -0.1, 0.0), (0.0, 0.0, 0.0)),
        description="waypoints in order: offsets from the initial task position (relative = "
        "true) or task positions, m (2 or 3 values per point for a planar or spatial position, "
        "6 for a full pose; longer points are cut to the task's position axes)",
    )
    relative: bool = Field(True, description="points are offsets from the initial position")
    durations: float | tuple[float, ...] = Field(
        2.0, description="time of each segment, s (one value: every segment)"
    )
    dwell: float | tuple[float, ...] = Field(
        1.0, description="time at rest at each waypoint after reaching it, s (one value: all)"
    )
    start: float = Field(0.0, ge=0, description="time at rest before the first segment, s")

    @field_validator("points")
    @classmethod
    def _some(cls, v: tuple[tuple[float, ...], ...]) -> tuple[tuple[float, ...], ...]:
        if not v:
            raise ValueError("needs at least one waypoint")
        if len({len(p) for p in v}) != 1:
            raise ValueError("every waypoint needs the same number of values")
        return v

    @field_validator("durations")
    @classmethod
    def _positive(cls, v: float | tuple[float, ...]) -> float | tuple[float, ...]:
        if min(np.atleast_1d(v), default=1.0) <= 0:
            raise ValueError(f"must be > 0 (got {v!r})")
        return v

    @field_validator("dwell")
    @classmethod
    def _nonnegative(cls, v: float | tuple[float, ...]) -> float | tuple[float, ...]:
        if min(np.atleast_1d(v), default=0.0) < 0:
            raise ValueError(f"must be >= 0 (got {v!r})")
        return v


class WaypointsTrajectory(_Segments):
    """Rest-to-rest quintic segments through waypoints with dwell times."""

    description = "quintic rest-to-rest segments through waypoints, with a dwell at each"
    Options = WaypointsOptions

    def __init__(self, options: WaypointsOptions | None = None, context: Any = None, **kw: Any):
        self.options = o = options if options is not None else WaypointsOptions(**kw)
        self.name = "waypoints"
        x0 = None if context is None else context.x0
        n = 0 if x0 is None else np.size(x0)
        width = len(o.points[0])
        keep = width if n == 0 or width == n else min(width, position_axes(n))
        pts = np.array([p[:keep] for p in o.points], float)
        N = len(pts)
        T = _durations(o.durations, N, "durations")
        dwell = _durations(o.dwell, N, "dwell")
        self._setup(x0, pts, o.relative, T, dwell, o.start)

    def describe(self) -> dict[str, Any]:
        """Parameters for the settings table."""
        return {
            "xd(t)": "quintic rest-to-rest segments (s = 10 tau^3 - 15 tau^4 + 6 tau^5)",
            "x0 [task units]": self.x0.round(9).tolist(),
            "waypoints [task units]": self.B.round(9).tolist(),
            "segment starts [s]": self.starts.tolist(),
            "durations [s]": self.lengths.tolist(),
            "motion ends [s]": self.t_end,
        }
