"""Sensor and actuator models: encoder quantization, noise, measurement delay, torque limits.

The encoder reading at sample k is, in this order::

    q_noisy = q(t_k) + N(0, noise_std^2)              (additive Gaussian noise, seeded)
    q_meas  = delta * round(q_noisy / delta)            (quantization, delta = 2 pi / counts)
    reading = q_meas of sample k - delay                (whole samples; before the first
                                                         `delay` samples: the first reading)

Torque saturation clips the commanded torque per joint to [-limit, limit] before the plant.
The same seed gives the same noise sequence, bit for bit.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from robotfb.robots.base import Array


class Sensor:
    """Joint encoders with quantization, noise and delay. Holds its own rng and delay line.

    Unlike the other blocks a sensor has run state (the noise generator and the delay line), so
    a new one is made for every run by :meth:`fresh`.
    """

    def __init__(
        self,
        n: int,
        counts_per_rev: int | None = None,
        noise_std: float = 0.0,
        delay: int = 0,
        seed: int = 0,
    ) -> None:
        self.n = n
        self.counts_per_rev = counts_per_rev
        self.delta = 2 * math.pi / counts_per_rev if counts_per_rev else 0.0
        self.noise_std = float(noise_std)
        self.delay = int(delay)
        self.seed = int(seed)
        self._rng = np.random.default_rng(self.seed)
        self._line: deque[Array] = deque(maxlen=self.delay + 1)

    @property
    def ideal(self) -> bool:
        """True when the reading is the exact joint position."""
        return not self.delta and not self.noise_std and not self.delay

    def fresh(self) -> Sensor:
        """A new sensor with the same settings and a reset rng and delay line."""
        return Sensor(self.n, self.counts_per_rev, self.noise_std, self.delay, self.seed)

    def read(self, q: Array) -> Array:
        """The reading at this sample for true joint position ``q`` (rad)."""
        if self.ideal:
            return q
        m = q + self._rng.normal(0.0, self.noise_std, self.n) if self.noise_std else q.copy()
        if self.delta:
            m = self.delta * np.round(m / self.delta)
        if not self.delay:
            return m
        if not self._line:
            for _ in range(self.delay):
                self._line.append(m)
        self._line.append(m)
        return self._line[0]

    def describe(self) -> dict[str, object]:
        """Settings for the run's table."""
        return {
            "encoder counts/rev": self.counts_per_rev or "ideal (no quantization)",
            "quantum [rad]": self.delta,
            "noise std [rad]": self.noise_std,
            "delay [samples]": self.delay,
            "seed": self.seed,
        }

    def measurement_variance(self) -> float:
        """Variance of the reading error, rad^2: quantization delta^2/12 plus noise."""
        return self.delta**2 / 12.0 + self.noise_std**2
