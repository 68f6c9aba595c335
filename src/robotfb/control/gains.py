"""Controller and observer gains of the paper: alpha, Ko1, Ko2, Ko3, Kc.

All gain matrices are constant, positive-definite and diagonal (paper, after (25)); they are
stored as per-joint vectors of their diagonals. ``Ko2`` defaults to the relation required before
(42), ``Ko2 = alpha (Ko1 - alpha I)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]


def broadcast_gain(
    value: ArrayLike, n: int, name: str | None = None, robot: str = "the robot"
) -> Array:
    """A scalar or per-joint vector (gain, initial condition, limit) as an (n,) array.

    Raises
    ------
    ValueError
        When ``value`` is a vector whose length is not ``n``; the message starts with ``name``
        when given, e.g. ``Ko1 has 3 values but the robot has 2 joints``.
    """
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return np.full(n, float(arr))
    if arr.shape != (n,):
        what = f"{name} has" if name else "has"
        plural = "s" if arr.size != 1 else ""
        raise ValueError(f"{what} {arr.size} value{plural} but {robot} has {n} joints")
    return arr.copy()


@dataclass(frozen=True)
class Gains:
    """Gains of the observer (24)-(25) and controller (37).

    Attributes
    ----------
    alpha : float
        Positive scalar of (27)-(28), 1/s.
    Ko1, Ko2, Ko3, Kc : ndarray, shape (n,)
        Diagonals of the observer gains Ko1 (1/s), Ko2 (1/s^2), Ko3 (rad/s^2) and of the
        controller/observer gain Kc (N m s/rad in (37); 1/s in (24)).
    """

    alpha: float
    Ko1: Array
    Ko2: Array
    Ko3: Array
    Kc: Array

    @classmethod
    def create(
        cls,
        n: int,
        alpha: float,
        Ko1: ArrayLike,
        Ko3: ArrayLike,
        Kc: ArrayLike,
        Ko2: ArrayLike | None = None,
    ) -> Gains:
        """Broadcast the gains to ``n`` joints; ``Ko2`` defaults to ``alpha (Ko1 - alpha)``."""
        ko1 = broadcast_gain(Ko1, n, "Ko1")
        ko2 = derived_Ko2(alpha, ko1) if Ko2 is None else broadcast_gain(Ko2, n, "Ko2")
        return cls(
            alpha=float(alpha),
            Ko1=ko1,
            Ko2=ko2,
            Ko3=broadcast_gain(Ko3, n, "Ko3"),
            Kc=broadcast_gain(Kc, n, "Kc"),
        )

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.Ko1.size)

    def as_dict(self) -> dict[str, Any]:
        """Plain values for tables and JSON."""
        return {
            "alpha": self.alpha,
            "Ko1": self.Ko1.tolist(),
            "Ko2": self.Ko2.tolist(),
            "Ko3": self.Ko3.tolist(),
            "Kc": self.Kc.tolist(),
        }


def derived_Ko2(alpha: float, Ko1: Array) -> Array:
    """The gain relation required before (42): ``Ko2 = alpha (Ko1 - alpha I)``."""
    return alpha * (np.asarray(Ko1, dtype=float) - alpha)
