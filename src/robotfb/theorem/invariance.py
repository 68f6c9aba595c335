"""Certified forward invariance of the region Theorem 1's bounds hold on (planar arm).

The bounds rho_c, rho_o hold on ``Omega = {||z|| <= R, q on the branch of qd, sigma_min(J(q))
>= floor}``; the ball ``||z|| <= R`` alone contains every q, singular ones included, so V
decreasing does not by itself keep the motion in Omega. The argument certified here:

1. ``V = 1/2 e'e + 1/2 r'M r + 1/2 qt'qt + 1/2 s's + P`` (53) with ``P >= 0`` (the role of
   (48)), so ``||e|| <= sqrt(2 V)``; while the motion is in Omega, V does not increase (the
   theorem's conditions), so ``||e(t)|| <= E = sqrt(2 V(0))`` and ``||z(t)|| <= R``.
2. For the planar arm ``sigma_min(J)`` and the reach ``|x| = |f(q)|``, ``|x|^2 = l1^2 + l2^2 +
   2 l1 l2 cos q2``, are functions of q2 alone, and |x| is monotone in |q2| on [0, pi]. With
   ``[r_in, r_out]`` the reach of the q2 on the branch where ``sigma_min(J) >= floor``
   (certified on q2 boxes, :func:`reach_band`), every q whose task point lies within that band
   is on the branch (the branch changes only through q2 = 0 or pi, reach l1 + l2 or |l1 - l2|,
   outside the band) and above the floor.
3. ``e = xd(t) - f(q)``, so ``||e|| <= R'`` keeps ``|f(q)|`` within ``[|xd(t)| - R', |xd(t)| +
   R']``; the largest such ``R'`` inside the band along one period is
   ``R' = min_t min(|xd(t)| - r_in, r_out - |xd(t)|)`` (a certified lower bound on time boxes,
   :func:`largest_radius`).

So when ``E <= R'`` (and q(0) is on the branch above the floor) the motion cannot leave Omega
before V increases, and V cannot increase in Omega: Omega is forward invariant for this start,
and so is every ball ``||z|| <= R'`` intersected with a sublevel set ``V <= R'^2 / 2``.
Otherwise the certificate is not supported: INCONCLUSIVE, with E and R' named.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from robotfb.theorem import planar2_loop as P
from robotfb.theorem.interval import Interval, sqr, sqrt

#: q2 boxes on the branch (reach band) and time boxes per period (R')
Q2_BOXES, T_BOXES = 8192, 16384


def _reach(p: P.Plant2, c2: Interval) -> Interval:
    """``|f(q)| = sqrt(l1^2 + l2^2 + 2 l1 l2 cos q2)``, enclosed (the constants too)."""
    l1, l2 = Interval(p.l1), Interval(p.l2)
    return sqrt(sqr(l1) + sqr(l2) + Interval(2.0) * l1 * l2 * c2)


def reach_band(p: P.Plant2, floor: float, boxes: int = Q2_BOXES) -> tuple[float, float] | None:
    """``(r_in, r_out)``: every reach strictly inside is attained only by q2 on the branch with
    ``sigma_min(J) >= floor`` (certified), or None when the certainly-good q2 do not form one
    run of boxes."""
    edges = np.linspace(0.0, math.pi, boxes + 1)
    a, b = edges[:-1], edges[1:]
    c2 = P.cos(Interval(a, b))
    good = P.sigma_min_J(p, c2).lo >= floor
    if not good.any():
        return None
    idx = np.flatnonzero(good)
    if idx[-1] - idx[0] + 1 != idx.size:
        return None
    r = _reach(p, c2)
    below, above = np.arange(idx[0]), np.arange(idx[-1] + 1, boxes)
    # reach decreases with |q2|: bad boxes below the good run reach farther, above nearer
    r_out = float(r.lo[below].min()) if below.size else float(r.lo[idx[0]])
    r_in = float(r.hi[above].max()) if above.size else float(r.hi[idx[-1]])
    return r_in, r_out


def largest_radius(
    p: P.Plant2, period: float, band: tuple[float, float], boxes: int = T_BOXES
) -> tuple[float, float]:
    """Bracket of ``R' = min_t min(|xd(t)| - r_in, r_out - |xd(t)|)`` over one period: the
    certified lower end on time boxes, the upper end at the boxes' midpoints."""
    r_in, r_out = band
    edges = np.linspace(0.0, period * (1 + 1e-9), boxes + 1)
    x = P.xd_derivs(p, Interval(edges[:-1], edges[1:]), 0)[0]
    rho = sqrt(sqr(x[0]) + sqr(x[1]))
    lo = np.minimum(rho.lo - r_in, r_out - rho.hi)
    lo = float(np.nextafter(lo.min(), -np.inf))
    mids = 0.5 * (edges[:-1] + edges[1:])
    xm = P.xd_derivs(p, mids, 0)[0]
    rm = np.hypot(xm[0], xm[1])
    return lo, float(np.minimum(rm - r_in, r_out - rm).min())


@dataclass(frozen=True)
class Invariance:
    """``E = sqrt(2 V(0))`` (upper end), the bracket of R', the band and whether ``E <= R'``."""

    e_bound: float
    r_prime: tuple[float, float]
    band: tuple[float, float] | None
    certified: bool

    def reason(self) -> str | None:
        """Why invariance is not certified (None when it is)."""
        if self.certified:
            return None
        if self.band is None or self.r_prime[0] <= 0:
            return (
                "forward invariance of the region is not certified: the desired path is not "
                "strictly inside the reach band where sigma_min(J) >= the floor (R' <= 0)"
            )
        return (
            f"forward invariance of the region is not certified: ||e|| <= sqrt(2 V(0)) = "
            f"{self.e_bound:.4g} m, but only ||e|| <= R' = {self.r_prime[0]:.4g} m keeps the "
            f"arm on the branch with sigma_min(J) >= the floor (reach band [{self.band[0]:.4g}, "
            f"{self.band[1]:.4g}] m); the bounds are not shown to hold along the motion"
        )


def check(p: P.Plant2, period: float, floor: float, v0_hi: float) -> Invariance:
    """The argument of the module docstring for ``V(0) <= v0_hi``."""
    e_bound = float(np.nextafter(math.sqrt(2.0 * max(v0_hi, 0.0)), np.inf))
    band = reach_band(p, floor)
    if band is None:
        return Invariance(e_bound, (-math.inf, -math.inf), None, False)
    rp = largest_radius(p, period, band)
    return Invariance(e_bound, rp, band, e_bound <= rp[0])
