"""Vectorised interval arithmetic with outward rounding, and forward-mode derivatives on it.

An :class:`Interval` holds two float arrays ``lo <= hi`` (one entry per box of a
branch-and-bound). Every operation rounds outward: the result of ``+ - * /`` and ``sqrt``
(correctly rounded in IEEE 754) is widened by one ulp with :func:`numpy.nextafter`; ``sin`` and
``cos`` (numpy's libm, accurate to within one ulp but not guaranteed correctly rounded) by
:data:`TRIG_ULPS` ulps plus ``1e-300``. So the enclosure property holds: for every point ``x`` of
the argument intervals, ``f(x)`` lies in the computed interval of ``f``.

A :class:`Dual` carries an :class:`Interval` value and its gradient (a tuple of intervals) with
respect to a few seeded variables: evaluated over a box it encloses the Jacobian over that box,
which is what the mean-value (centred) forms of :mod:`robotfb.theorem.certified` need.

The module-level :func:`sin`, :func:`cos`, :func:`sqrt` dispatch on the argument type, so one
formula works on floats (numpy arrays), intervals and duals alike.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from robotfb.robots.base import Array

#: ulps by which sin and cos are widened (numpy's libm is within 1 ulp)
TRIG_ULPS = 2
_INF = math.inf
_TWO_PI = 2 * math.pi


def _dn(x: Array) -> Array:
    return np.nextafter(x, -_INF)


def _up(x: Array) -> Array:
    return np.nextafter(x, _INF)


def _clean(lo: Array, hi: Array) -> tuple[Array, Array]:
    """NaN ends (inf - inf, 0 * inf) become the whole line."""
    return np.where(np.isnan(lo), -_INF, lo), np.where(np.isnan(hi), _INF, hi)


class Interval:
    """Closed intervals ``[lo, hi]``, element-wise over arrays (one box per entry)."""

    __slots__ = ("hi", "lo")
    __array_ufunc__ = None  # numpy arrays and scalars defer to our reflected operators

    def __init__(self, lo: Any, hi: Any = None) -> None:
        self.lo = np.asarray(lo, dtype=float)
        self.hi = self.lo if hi is None else np.asarray(hi, dtype=float)

    # -- helpers --------------------------------------------------------------------------
    @staticmethod
    def of(x: Any) -> Interval:
        """``x`` as an interval (a float array becomes a point interval)."""
        return x if isinstance(x, Interval) else Interval(x)

    @property
    def mid(self) -> Array:
        """Midpoint."""
        return 0.5 * (self.lo + self.hi)

    @property
    def width(self) -> Array:
        """``hi - lo``."""
        return self.hi - self.lo

    def mag(self) -> Array:
        """``max |x|`` over the interval."""
        return np.maximum(np.abs(self.lo), np.abs(self.hi))

    def mig(self) -> Array:
        """``min |x|`` over the interval (0 when it contains 0)."""
        return np.where(self.contains_zero(), 0.0, np.minimum(abs(self.lo), abs(self.hi)))

    def contains_zero(self) -> Array:
        """True where ``0`` is in the interval."""
        return (self.lo <= 0) & (self.hi >= 0)

    def __getitem__(self, key: Any) -> Interval:
        return Interval(self.lo[key], self.hi[key])

    def __repr__(self) -> str:
        return f"Interval({self.lo!r}, {self.hi!r})"

    # -- arithmetic -----------------------------------------------------------------------
    def __neg__(self) -> Interval:
        return Interval(-self.hi, -self.lo)

    def __add__(self, o: Any) -> Interval:
        if isinstance(o, Dual):
            return NotImplemented
        o = Interval.of(o)
        with np.errstate(invalid="ignore"):  # inf - inf: NaN, made the whole line by _clean
            return Interval(*_clean(_dn(self.lo + o.lo), _up(self.hi + o.hi)))

    __radd__ = __add__

    def __sub__(self, o: Any) -> Interval:
        if isinstance(o, Dual):
            return NotImplemented
        o = Interval.of(o)
        with np.errstate(invalid="ignore"):
            return Interval(*_clean(_dn(self.lo - o.hi), _up(self.hi - o.lo)))

    def __rsub__(self, o: Any) -> Interval:
        return Interval.of(o) - self

    def __mul__(self, o: Any) -> Interval:
        if isinstance(o, Dual):
            return NotImplemented
        o = Interval.of(o)
        with np.errstate(invalid="ignore"):
            p = np.stack(
                np.broadcast_arrays(self.lo * o.lo, self.lo * o.hi, self.hi * o.lo, self.hi * o.hi)
            )
        p = np.where(np.isnan(p), 0.0, p)  # 0 * inf: the zero end wins (limits of products)
        return Interval(_dn(p.min(axis=0)), _up(p.max(axis=0)))

    __rmul__ = __mul__

    def recip(self) -> Interval:
        """``1 / x``; the whole line where the interval contains 0."""
        z = self.contains_zero()
        with np.errstate(divide="ignore"):
            lo = np.where(z, -_INF, _dn(1.0 / np.where(z, 1.0, self.hi)))
            hi = np.where(z, _INF, _up(1.0 / np.where(z, 1.0, self.lo)))
        return Interval(lo, hi)

    def __truediv__(self, o: Any) -> Interval:
        if isinstance(o, Dual):
            return NotImplemented
        return self * Interval.of(o).recip()

    def __rtruediv__(self, o: Any) -> Interval:
        return Interval.of(o) * self.recip()

    def sqr(self) -> Interval:
        """``x^2`` (tighter than ``x * x``)."""
        a, b = self.lo * self.lo, self.hi * self.hi
        lo = np.where(self.contains_zero(), 0.0, _dn(np.minimum(a, b)))
        return Interval(np.maximum(lo, 0.0), _up(np.maximum(a, b)))


def _trig(x: Interval, f: Any, peak: float) -> Interval:
    """sin (peak = pi/2) or cos (peak = 0) of an interval: ends, plus +-1 where reached."""
    a, b = f(x.lo), f(x.hi)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    for _ in range(TRIG_ULPS):
        lo, hi = _dn(lo), _up(hi)
    lo, hi = lo - 1e-300, hi + 1e-300
    slack = 1e-9 * (1.0 + np.abs(x.lo) + np.abs(x.hi))  # the test below is in floats: be wide
    wide = (x.hi - x.lo) >= _TWO_PI
    with np.errstate(invalid="ignore"):
        k = np.ceil((x.lo - slack - peak) / _TWO_PI)
        has_max = wide | (peak + k * _TWO_PI <= x.hi + slack)
        k = np.ceil((x.lo - slack - peak - math.pi) / _TWO_PI)
        has_min = wide | (peak + math.pi + k * _TWO_PI <= x.hi + slack)
    finite = np.isfinite(x.lo) & np.isfinite(x.hi)
    hi = np.where(has_max | ~finite, 1.0, np.minimum(hi, 1.0))
    lo = np.where(has_min | ~finite, -1.0, np.maximum(lo, -1.0))
    return Interval(lo, hi)


class Dual:
    """Value and gradient (forward mode) over intervals: ``val``, ``grad[k] = d val / d x_k``."""

    __slots__ = ("grad", "val")
    __array_ufunc__ = None

    def __init__(self, val: Interval, grad: tuple[Interval, ...]) -> None:
        self.val, self.grad = val, grad

    @staticmethod
    def variable(x: Interval, k: int, nvar: int) -> Dual:
        """The variable ``x_k`` of ``nvar``."""
        zero = Interval(np.zeros_like(x.lo))
        return Dual(x, tuple(Interval(np.ones_like(x.lo)) if j == k else zero for j in range(nvar)))

    def _lift(self, o: Any) -> Dual:
        if isinstance(o, Dual):
            return o
        v = Interval.of(o)
        zero = Interval(np.zeros_like(v.lo))
        return Dual(v, tuple(zero for _ in self.grad))

    def __neg__(self) -> Dual:
        return Dual(-self.val, tuple(-g for g in self.grad))

    def __add__(self, o: Any) -> Dual:
        o = self._lift(o)
        return Dual(self.val + o.val, tuple(a + b for a, b in zip(self.grad, o.grad, strict=True)))

    __radd__ = __add__

    def __sub__(self, o: Any) -> Dual:
        return self + (-self._lift(o))

    def __rsub__(self, o: Any) -> Dual:
        return self._lift(o) - self

    def __mul__(self, o: Any) -> Dual:
        o = self._lift(o)
        return Dual(
            self.val * o.val,
            tuple(a * o.val + self.val * b for a, b in zip(self.grad, o.grad, strict=True)),
        )

    __rmul__ = __mul__

    def __truediv__(self, o: Any) -> Dual:
        o = self._lift(o)
        inv = o.val.recip()
        return self * Dual(inv, tuple(-(g * inv.sqr()) for g in o.grad))

    def __rtruediv__(self, o: Any) -> Dual:
        return self._lift(o) / self

    def sqr(self) -> Dual:
        """``x^2``."""
        return Dual(self.val.sqr(), tuple(2.0 * self.val * g for g in self.grad))


Scalar = Any  # float array, Interval or Dual


def sin(x: Scalar) -> Scalar:
    """Sine of a float array, an interval or a dual."""
    if isinstance(x, Dual):
        c = cos(x.val)
        return Dual(sin(x.val), tuple(c * g for g in x.grad))
    if isinstance(x, Interval):
        return _trig(x, np.sin, math.pi / 2)
    return np.sin(x)


def cos(x: Scalar) -> Scalar:
    """Cosine of a float array, an interval or a dual."""
    if isinstance(x, Dual):
        s = sin(x.val)
        return Dual(cos(x.val), tuple(-(s * g) for g in x.grad))
    if isinstance(x, Interval):
        return _trig(x, np.cos, 0.0)
    return np.cos(x)


def sqrt(x: Scalar) -> Scalar:
    """Square root (of the non-negative part, for intervals)."""
    if isinstance(x, Interval):
        lo = np.maximum(_dn(np.sqrt(np.maximum(x.lo, 0.0))), 0.0)
        return Interval(lo, _up(np.sqrt(np.maximum(x.hi, 0.0))))
    if isinstance(x, Dual):
        v = sqrt(x.val)
        half_inv = 0.5 * v.recip()
        return Dual(v, tuple(g * half_inv for g in x.grad))
    return np.sqrt(x)


def sqr(x: Scalar) -> Scalar:
    """``x^2``."""
    return x.sqr() if isinstance(x, Interval | Dual) else x * x


def upper(x: Scalar) -> Array:
    """Upper end (a float array is its own bound)."""
    return x.hi if isinstance(x, Interval) else np.asarray(x, float)


def lower(x: Scalar) -> Array:
    """Lower end."""
    return x.lo if isinstance(x, Interval) else np.asarray(x, float)


def norm_2xk_upper(rows: tuple[list[Scalar], list[Scalar]]) -> Array:
    """Upper bound of the spectral norm of a 2 x k matrix given by its two rows."""
    return upper(norm_2xk(rows))


def norm_2xk(rows: tuple[list[Scalar], list[Scalar]]) -> Scalar:
    """Spectral norm of a 2 x k matrix given by its two rows (float, interval or dual).

    ``||A||^2 = lambda_max(A A^T)``, the larger root of the 2 x 2 Gram matrix
    ``[[g11, g12], [g12, g22]]``: ``(g11 + g22)/2 + sqrt(((g11 - g22)/2)^2 + g12^2)``.
    """
    r1, r2 = rows
    g11 = sum((sqr(a) for a in r1), start=0.0 * r1[0])
    g22 = sum((sqr(a) for a in r2), start=0.0 * r2[0])
    g12 = sum((a * b for a, b in zip(r1, r2, strict=True)), start=0.0 * r1[0])
    lam = 0.5 * (g11 + g22) + sqrt(sqr(0.5 * (g11 - g22)) + sqr(g12))
    return sqrt(lam)
