"""The radial bound of rho_o (robotfb.theorem.radial): never below the supremum it bounds
(80-digit decimal arithmetic, dense float sampling), tight, and right at the edges."""

from __future__ import annotations

import math
from decimal import Decimal, localcontext

import numpy as np
import pytest

from robotfb.theorem.radial import radial_bound


def _f80(na, a, b, k, eps, s):
    """``min(na, (a + b s) / rho) + k s^2 / rho`` with 80 significant digits."""
    na, a, b, k, eps, s = (Decimal(float(x)) for x in (na, a, b, k, eps, s))
    rho = (eps * eps + s * s).sqrt()
    if rho == 0:
        return na
    return min(na, (a + b * s) / rho) + k * s * s / rho


def _sup80(args, n=240, rounds=30):
    """A lower estimate of the supremum over ``[0, smax]``: the best of ``n`` points of a grid
    dense near 0 and uniform, refined by golden-section steps around it (80 digits)."""
    smax = float(args[-1])
    grid = {smax * (i / n) ** 3 for i in range(n + 1)} | {smax * i / n for i in range(n + 1)}
    grid = sorted(grid)
    with localcontext() as ctx:
        ctx.prec = 80
        vals = [_f80(*args[:-1], s) for s in grid]
        i = max(range(len(grid)), key=vals.__getitem__)
        lo, hi = Decimal(grid[max(i - 1, 0)]), Decimal(grid[min(i + 1, len(grid) - 1)])
        best = vals[i]
        g = (Decimal(5).sqrt() - 1) / 2
        for _ in range(rounds):
            x1, x2 = hi - g * (hi - lo), lo + g * (hi - lo)
            f1, f2 = (_f80(*args[:-1], float(x)) for x in (x1, x2))
            best = max(best, f1, f2)
            if f1 >= f2:
                hi = x2
            else:
                lo = x1
        return best


def _cases(m, seed):
    rng = np.random.default_rng(seed)
    na = 10 ** rng.uniform(-1, 4, m)
    a = na * 10 ** rng.uniform(-3, 1, m) * rng.uniform(0.1, 1, m)
    b = na * rng.uniform(0, 1, m)
    k = 10 ** rng.uniform(-3, 2, m)
    eps = 10 ** rng.uniform(-6, 1, m) * (rng.uniform(size=m) > 0.1)  # some on the path
    smax = 10 ** rng.uniform(-3, 2, m)
    return na, a, b, k, eps, smax


def test_bound_is_above_the_80_digit_supremum_and_tight():
    cols = _cases(60, 1)
    ub = radial_bound(*cols)
    for i in range(60):
        args = tuple(float(c[i]) for c in cols)
        sup = _sup80(args)
        assert Decimal(float(ub[i])) >= sup, args
        assert float(ub[i]) <= float(sup) * (1 + 1e-3), args


def test_bound_is_above_dense_float_samples():
    m = 600
    na, a, b, k, eps, smax = _cases(m, 2)
    ub = radial_bound(na, a, b, k, eps, smax)
    u = np.concatenate([np.linspace(0, 1, 3001) ** 3, np.linspace(0, 1, 3001)])
    s = smax[:, None] * u[None]
    rho = np.sqrt(eps[:, None] ** 2 + s**2)
    with np.errstate(divide="ignore", invalid="ignore"):
        f = np.minimum(na[:, None], (a[:, None] + b[:, None] * s) / rho)
        f = np.where(np.isnan(f), na[:, None], f) + k[:, None] * s * np.where(rho > 0, s / rho, 1)
    sup = f.max(axis=1)
    assert np.all(ub >= sup)
    assert np.median(ub / sup - 1) < 1e-9 and np.percentile(ub / sup - 1, 99) < 1e-3


def test_edges():
    # no room in the ball: min(na, a / eps), inflated by INFLATE
    assert radial_bound(10.0, 3.0, 1.0, 5.0, 1.0, 0.0)[0] == pytest.approx(3.0, rel=1e-11)
    assert radial_bound(2.0, 3.0, 1.0, 5.0, 1.0, 0.0)[0] == pytest.approx(2.0, rel=1e-11)
    # on the path (eps = 0): the linear part near ||z|| = 0 is capped by na
    assert radial_bound(7.0, 1.0, 0.5, 0.0, 0.0, 1.0)[0] == pytest.approx(7.0, rel=1e-11)
    # the quadratic part alone: k smax at the edge of the ball
    assert radial_bound(0.0, 0.0, 0.0, 2.0, 0.0, 3.0)[0] == pytest.approx(6.0, rel=1e-11)
    # G peaks inside: sqrt(a^2 / eps^2 + b^2) = 5 at s* = b eps^2 / a = 4 / 3 (k = 0)
    assert radial_bound(100.0, 3.0, 4.0, 0.0, 1.0, 10.0)[0] == pytest.approx(5.0, rel=1e-9)
    # unknown inputs give no bound
    assert math.isinf(radial_bound(math.inf, 1.0, 1.0, 1.0, 1.0, 1.0)[0])
    assert math.isinf(radial_bound(1.0, math.nan, 1.0, 1.0, 1.0, 1.0)[0])


def test_never_below_the_sum_of_suprema_form():
    """The bound is below the old ``na + k smax`` (up to the inflation) and monotone in its
    inputs up to its tightness (the cells differ): larger na, a, b, k or smax, or smaller
    eps, do not lower it."""
    na, a, b, k, eps, smax = _cases(400, 3)
    ub = radial_bound(na, a, b, k, eps, smax)
    assert np.all(ub <= (na + k * smax) * (1 + 1e-11) + 1e-150)
    for j, factor in ((0, 1.1), (1, 1.3), (2, 1.2), (3, 1.5), (5, 1.1), (4, 0.7)):
        cols = [na, a, b, k, eps, smax]
        cols[j] = cols[j] * factor
        assert np.all(radial_bound(*cols) >= ub * (1 - 1e-4))
