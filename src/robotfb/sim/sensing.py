"""Sensor and actuator models: encoder quantization, noise, measurement delay, torque limits.

The encoder reading at sample k is, in this order::

    q_noisy = q(t_k) + N(0, noise_std^2)              (additive Gaussian noise, seeded)
    q_meas  = delta * round(q_noisy / delta)            (quantization, delta = 2 pi / counts)
    reading = q_meas of sample k - delay                (whole samples; before the first
                                                         `delay` samples: the first reading)

The delay line is a ring buffer of ``delay + 1`` readings: O(1) per sample whatever the delay.
Torque saturation clips the commanded torque per joint to [-limit, limit] before the plant.
The same seed gives the same noise sequence, bit for bit. The kernels :func:`sense` and
:func:`saturate` are the one implementation, used by :class:`Sensor` and by the driver.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

from robotfb.kernels import kernel
from robotfb.robots.base import Array

#: Sensor parameters: ``delta`` the quantum (rad, 0 = none), ``delay`` (samples), ``noisy``.
SensorParams = namedtuple("SensorParams", "delta delay noisy")


@kernel(inline="always")
def sense(S, k, q, noise, line, qm):
    """The reading of sample ``k`` (k = 0, 1, ...) into ``qm``: noise (``noise`` is this
    sample's draw, read when ``S.noisy``), quantization, then the delay ring ``line``
    (``delay + 1`` rows)."""
    n = q.size
    for i in range(n):
        m = q[i]
        if S.noisy:
            m = m + noise[i]
        if S.delta > 0:
            m = S.delta * np.rint(m / S.delta)  # = np.round (half to even), cheaper to compile
        qm[i] = m
    if S.delay > 0:
        d1 = S.delay + 1
        slot = k % d1
        for i in range(n):
            line[slot, i] = qm[i]
        src = 0 if k < S.delay else (k - S.delay) % d1
        for i in range(n):
            qm[i] = line[src, i]


@kernel(inline="always")
def saturate(limit, tau):
    """Clip ``tau`` per joint to ``[-limit, limit]`` (N m) in place."""
    for i in range(tau.size):
        tau[i] = min(max(tau[i], -limit[i]), limit[i])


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
        self._rng: np.random.Generator | None = None  # made at the first draw (the same stream)
        self._line = np.zeros((self.delay + 1, n))
        self._k = 0

    @property
    def params(self) -> SensorParams:
        """The record of :func:`sense`."""
        return SensorParams(float(self.delta), int(self.delay), bool(self.noise_std))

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
        noise = self.draws(1)[0]
        qm = np.empty(self.n)
        sense(self.params, self._k, np.asarray(q, float), noise, self._line, qm)
        self._k += 1
        return qm

    def draws(self, count: int) -> Array:
        """The noise of the next ``count`` samples, (count, n), from this sensor's generator
        (consecutive calls continue one stream: the same draws as one call for all)."""
        if not self.noise_std:
            return np.zeros((count, self.n))
        if self._rng is None:
            self._rng = np.random.default_rng(self.seed)
        return self._rng.normal(0.0, self.noise_std, (count, self.n))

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
