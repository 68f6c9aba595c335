"""The paper's desired trajectory (Section V) and, more generally, a per-axis sinusoid.

The paper gives only the velocity (64), ``x_d' = [-0.05 sin(0.1 t), 0.04 cos(0.2 t)]`` m/s.
Integrating it needs ``x_d(0)``, which the paper does not give; this project takes (a documented
choice, see ``paper/EQUATIONS.md``)::

    x_d(t) = [0.5 cos(0.1 t), 0.6 + 0.2 sin(0.2 t)]  m

whose derivative is exactly (64). In general each axis ``i`` is
``x_d_i(t) = center_i + amplitude_i sin(omega_i t + phase_i)``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from pydantic import BaseModel, ConfigDict, Field, model_validator

from robotfb.trajectories.base import Array, TrajectoryBase


class SinusoidOptions(BaseModel):
    """Per-axis sinusoid ``center + amplitude sin(omega t + phase)``; defaults: the paper's."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    center: tuple[float, ...] = Field((0.0, 0.6), description="centre of each axis, m")
    amplitude: tuple[float, ...] = Field((0.5, 0.2), description="amplitude of each axis, m")
    omega: tuple[float, ...] = Field((0.1, 0.2), description="angular frequency, rad/s")
    phase: tuple[float, ...] = Field(
        (math.pi / 2, 0.0), description="phase, rad (pi/2 turns sin into cos)"
    )

    @model_validator(mode="after")
    def _same_length(self) -> SinusoidOptions:
        lengths = {len(self.center), len(self.amplitude), len(self.omega), len(self.phase)}
        if len(lengths) != 1:
            raise ValueError("center, amplitude, omega and phase must have the same length")
        return self


class PaperTrajectory(TrajectoryBase):
    """x_d(t) = [0.5 cos(0.1 t), 0.6 + 0.2 sin(0.2 t)] m, the integral of the paper's (64)."""

    description = "paper Section V: xd = [0.5 cos(0.1 t), 0.6 + 0.2 sin(0.2 t)] m, xd' = (64)"
    Options = SinusoidOptions

    def __init__(
        self, options: SinusoidOptions | None = None, context: Any = None, **kwargs: Any
    ) -> None:
        opts = options if options is not None else SinusoidOptions(**kwargs)
        self.options = opts
        self.name = "paper"
        self.n = len(opts.center)
        self._c = np.array(opts.center)[:, None]
        self._a = np.array(opts.amplitude)[:, None]
        self._w = np.array(opts.omega)[:, None]
        self._ph = np.array(opts.phase)[:, None]

    def derivatives(self, t: ArrayLike, order: int = 2) -> tuple[Array, ...]:
        """``(x_d, x_d', ..., x_d^(order))``, m, m/s, m/s^2, ... (any order >= 0)."""
        scalar = np.ndim(t) == 0
        tt = np.atleast_1d(np.asarray(t, dtype=float))[None, :]
        arg = self._w * tt + self._ph
        s = np.sin(arg)
        c = np.cos(arg) if order > 0 else s
        # d^k/dt^k sin(w t + ph) = w^k sin(w t + ph + k pi/2): sin, cos, -sin, -cos, ...
        cycle = (s, c, -s, -c)
        out = []
        for k in range(order + 1):
            val = self._a * self._w**k * cycle[k % 4]
            if k == 0:
                val = val + self._c
            out.append(val[:, 0] if scalar else val)
        return tuple(out)

    def describe(self) -> dict[str, Any]:
        """Parameters for the settings table."""
        o = self.options
        xd0 = self.derivatives(0.0, 0)[0]
        return {
            "xd(t)": "center + amplitude sin(omega t + phase)",
            "xd(0) [m] (not in the paper, which gives only xd' (64))": xd0.round(12).tolist(),
            "center [m]": list(o.center),
            "amplitude [m]": list(o.amplitude),
            "omega [rad/s]": list(o.omega),
            "phase [rad]": [round(p, 6) for p in o.phase],
        }
