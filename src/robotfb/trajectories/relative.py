"""Trajectories relative to the initial end-effector pose, for 2-D, 3-D and 6-D tasks.

Both start at the initial task position ``x0 = f(q0)`` (so e(0) = 0 at rest) and move only the
position coordinates; for a pose task the orientation part is held at its initial value
(``xd[3:] = x0[3:]``, zero angular velocity).

- ``circle``: ``x0 + radius [cos(w t) - 1, sin(w t)]`` in the chosen plane, ``w = 2 pi / period``;
- ``lissajous``: ``x0 + amplitude_k sin(2 pi t / period_k)`` on each position axis.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from pydantic import BaseModel, ConfigDict, Field

from robotfb.trajectories.base import Array, TrajectoryBase, position_axes
from robotfb.validators import TwoAxes


def _position_axes(n: int) -> int:
    """Number of position coordinates of an n-dimensional task (2, 3, or 3 of 6)."""
    if n in (2, 3, 6):
        return position_axes(n)
    raise ValueError(f"relative trajectories support 2-, 3- and 6-D tasks (got {n})")


class CircleOptions(BaseModel):
    """A circle through the initial position."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    radius: float = Field(0.05, gt=0, description="radius, m")
    period: float = Field(10.0, gt=0, description="time per revolution, s")
    plane: TwoAxes = Field("xy", description="two task position axes of the circle (2-D: 'xy')")


class LissajousOptions(BaseModel):
    """A Lissajous figure about the initial position."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    amplitude: tuple[float, ...] = Field((0.05, 0.05, 0.03), description="per axis, m")
    period: tuple[float, ...] = Field((10.0, 5.0, 20.0), description="per axis, s")


class _Relative(TrajectoryBase):
    name = "relative"

    def __init__(self, x0: ArrayLike | None) -> None:
        if x0 is None:
            raise ValueError(f"trajectory {self.name!r} needs the robot's initial task position")
        self.x0 = np.asarray(x0, float).copy()
        self.n = self.x0.size
        self.p = _position_axes(self.n)

    def _offsets(self, t: Array, k: int) -> Array:  # (p, m) k-th derivative of the offset
        raise NotImplementedError

    def derivatives(self, t: ArrayLike, order: int = 2) -> tuple[Array, ...]:
        """``(x_d, x_d', ..., x_d^(order))``; orientation coordinates (pose tasks) held."""
        scalar = np.ndim(t) == 0
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        out = []
        for k in range(order + 1):
            val = np.zeros((self.n, tt.size))
            if k == 0:
                val += self.x0[:, None]
            val[: self.p] += self._offsets(tt, k)
            out.append(val[:, 0] if scalar else val)
        return tuple(out)


class CircleTrajectory(_Relative):
    """Circle of given radius and period through the initial end-effector position."""

    description = "circle through the initial end-effector position (orientation held)"
    Options = CircleOptions

    def __init__(
        self, options: CircleOptions | None = None, context: Any = None, **kw: Any
    ) -> None:
        self.options = options if options is not None else CircleOptions(**kw)
        self.name = "circle"
        super().__init__(None if context is None else context.x0)
        axes = "xy" if self.p == 2 else "xyz"
        plane = self.options.plane
        if not set(plane) <= set(axes):
            raise ValueError(f"plane {plane!r} is not made of the task axes {axes!r}")
        self._i, self._j = axes.index(plane[0]), axes.index(plane[1])
        self._w = 2 * math.pi / self.options.period

    def _offsets(self, t: Array, k: int) -> Array:
        r, w = self.options.radius, self._w
        out = np.zeros((self.p, t.size))
        # d^k/dt^k of r cos(w t) and r sin(w t)
        out[self._i] = r * w**k * np.cos(w * t + k * math.pi / 2) - (r if k == 0 else 0.0)
        out[self._j] = r * w**k * np.sin(w * t + k * math.pi / 2)
        return out

    def describe(self) -> dict[str, Any]:
        """Parameters for the settings table."""
        o = self.options
        return {
            "x0 [task units]": self.x0.round(9).tolist(),
            "radius [m]": o.radius,
            "period [s]": o.period,
            "plane": o.plane,
        }


class LissajousTrajectory(_Relative):
    """Lissajous figure about the initial end-effector position (orientation held)."""

    description = "Lissajous figure about the initial end-effector position (orientation held)"
    Options = LissajousOptions

    def __init__(
        self, options: LissajousOptions | None = None, context: Any = None, **kw: Any
    ) -> None:
        self.options = options if options is not None else LissajousOptions(**kw)
        self.name = "lissajous"
        super().__init__(None if context is None else context.x0)
        a, T = self.options.amplitude, self.options.period
        if len(a) < self.p or len(T) < self.p:
            raise ValueError(f"amplitude and period need {self.p} values (one per position axis)")
        self._a = np.array(a[: self.p])[:, None]
        self._w = (2 * math.pi / np.array(T[: self.p]))[:, None]

    def _offsets(self, t: Array, k: int) -> Array:
        return self._a * self._w**k * np.sin(self._w * t[None, :] + k * math.pi / 2)

    def describe(self) -> dict[str, Any]:
        """Parameters for the settings table."""
        return {
            "x0 [task units]": self.x0.round(9).tolist(),
            "amplitude [m]": self._a[:, 0].tolist(),
            "period [s]": (2 * math.pi / self._w[:, 0]).tolist(),
        }
