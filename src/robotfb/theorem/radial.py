"""The radial bound of ``rho_o`` (44): the two parts of ``Nb`` (42) at the same ``||z||``.

For fixed ``(t, q)`` the observer term of (42) is ``Nb = c0 + L v - M^{-1} Vm(q, r) r`` with
``v = (r, qt, s)`` and ``z = (e, v)`` (:mod:`robotfb.theorem.certified`). With ``eps = |e|``,
``sigma = |v|`` and ``rho = ||z|| = sqrt(eps^2 + sigma^2)``:

* ``|c0 + L v| <= NA rho`` with ``NA = ||[C | L]||`` (``c0 = C e``), and also
  ``|c0 + L v| <= a + b sigma`` with ``a = |c0|``, ``b = ||L||``;
* ``|M^{-1} Vm(q, r) r| <= k |r|^2 <= k sigma^2`` with ``k = ||M^{-1}|| p1 |sin q2| kappa``;

so ``||Nb|| / ||z|| <= F(sigma) = min(NA, (a + b sigma) / rho) + k sigma^2 / rho`` with
``sigma^2 <= R^2 - eps^2`` (the region ``||z|| <= R``). Adding the two suprema instead
(``NA + k sqrt(R^2 - eps^2)``, the bound used before) counts the linear part at its peak
(small ``||z||``, where ``c0 / |e|`` binds) together with the quadratic part at its peak (the
edge of the ball): for the paper's scenario that sum was about 35% above the supremum.

``F`` is nondecreasing in ``NA, a, b, k`` and nonincreasing in ``eps``, so over a box it is
bounded by ``F`` at the upper ends of ``NA, a, b, k`` and the lower end of ``eps``, on
``[0, sqrt(R^2 - eps_lo^2)]``. :func:`radial_bound` bounds ``sup F`` there by cells
``[s0, s1]``:

* ``G = (a + b sigma) / rho`` rises up to ``sigma* = b eps^2 / a`` and falls after it: on a
  cell that surely misses ``sigma*`` it is at most ``max(G(s0), G(s1))``, on any cell at most
  ``min((a + b s1) / rho(s0), sqrt(a^2 / eps^2 + b^2))`` (Cauchy-Schwarz);
* ``H = k sigma^2 / rho`` rises with sigma: at most ``k s1 (s1 / rho(s1))``;
* ``Phi = G + H = (a + b sigma + k sigma^2) / rho`` has a derivative of the sign of
  ``P = k sigma^3 + (2 k eps^2 - a) sigma + b eps^2``, convex on ``sigma >= 0``, so its range
  on a cell is spanned by its end values and its value at ``sqrt((a - 2 k eps^2) / (3 k))``
  when that point is in the cell; where the sign is certain ``Phi`` is at most its larger end
  value (second-order tight near a smooth maximum), elsewhere at most ``G_cell + H(s1)``;

and ``F <= min(NA + H(s1), Phi_cell)`` on the cell. The ``KEEP`` cells of largest bound are
split again, ``ROUNDS`` times; the bound is the largest over all cells left.

Rounding: the bound of a cell is at most 16 of ``+ * / sqrt`` on non-negative floats (no
subtraction), each with a relative error at most ``2^-53`` (absolute ``2^-1074`` in the
subnormal range), with no division by a denominator below ``TINY`` (such a quotient is taken as
``inf``); so the computed largest cell bound times ``1 + INFLATE`` plus ``ABS_SLACK`` bounds
the exact one. The two decisions that choose a cell's form (misses ``sigma*``; the sign of
``P``) carry a relative margin of 1e-9, far above the rounding of the few operations that
compute them.
"""

from __future__ import annotations

import numpy as np

from robotfb.robots.base import Array

#: cells of the first round and of each refinement
CELLS = 16
#: refinement rounds; each splits the ``KEEP`` largest cells of the row into ``CELLS / KEEP``
ROUNDS = 4
KEEP = 2
#: relative and absolute inflation of the float cell bounds (see the module docstring)
INFLATE = 1e-12
ABS_SLACK = 1e-200
#: denominators below this are not divided by
TINY = 1e-100


def _ratio(num: Array, den: Array) -> Array:
    """``num / den`` for non-negative floats; ``inf`` where ``den < TINY`` or the result is NaN."""
    ok = den >= TINY
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        out = np.where(ok, num / np.where(ok, den, 1.0), np.inf)
    return np.where(np.isnan(out), np.inf, out)


def _cell(na: Array, a: Array, b: Array, k: Array, e2: Array, s0: Array, s1: Array) -> Array:
    """Upper bound of ``F`` on the cells ``[s0, s1]`` (arrays broadcast over a cell axis)."""
    r0 = np.sqrt(e2 + s0 * s0)
    r1 = np.sqrt(e2 + s1 * s1)
    # G = (a + b s) / rho rises up to s* = b eps^2 / a and falls after it: on a cell that
    # surely misses s* its largest value is at an end; on one that may hold s*, the largest
    # value of G is sqrt(a^2 / eps^2 + b^2) (Cauchy-Schwarz), and (a + b s1) / rho(s0) bounds G
    g_ends = np.maximum(_ratio(a + b * s0, r0), _ratio(a + b * s1, r1))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        star = np.where(a > 0, b * e2 / np.where(a > 0, a, 1.0), np.inf)
    misses = (s1 <= star * (1 - 1e-9)) | (s0 >= star * (1 + 1e-9))
    peak = np.sqrt(_ratio(a, np.sqrt(e2)) ** 2 + b * b)
    g = np.where(misses, g_ends, np.minimum(peak, _ratio(a + b * s1, r0)))
    # H = k s^2 / rho rises with s; s / rho <= 1
    h = k * s1 * np.minimum(_ratio(s1, r1), 1.0)
    h = np.where(np.isnan(h), np.inf, h)
    # Phi = G + H = (a + b s + k s^2) / rho has the sign of P = k s^3 + (2 k eps^2 - a) s +
    # b eps^2 as derivative: where P surely keeps a sign on the cell, Phi is at most its value
    # at one end; elsewhere (a stationary point may be in the cell) at most G_cell + H(s1)
    # P is convex on s >= 0 (P'' = 6 k s): its largest value on a cell is at an end and its
    # smallest at an end or at s_m = sqrt(-c / (3 k)) (where P' = 0) when s_m is in the cell
    c = 2.0 * k * e2 - a
    be2 = b * e2
    p0 = k * s0 * s0 * s0 + c * s0 + be2
    p1 = k * s1 * s1 * s1 + c * s1 + be2
    with np.errstate(divide="ignore", invalid="ignore"):
        sm = np.where((c < 0) & (k > 0), np.sqrt(np.maximum(-c, 0.0) / (3.0 * k)), np.inf)
    inside = (sm >= s0 * (1 - 1e-9)) & (sm <= s1 * (1 + 1e-9)) & np.isfinite(sm)
    pm = np.where(inside, np.where(inside, sm, 0.0) * (2.0 * c / 3.0) + be2, np.inf)
    p_lo, p_hi = np.minimum(np.minimum(p0, p1), pm), np.maximum(p0, p1)
    slack = 1e-9 * (k * s1 * s1 * s1 + (2.0 * k * e2 + a) * s1 + be2) + 1e-300
    phi0 = _ratio(a + b * s0 + k * s0 * s0, r0)
    phi1 = _ratio(a + b * s1 + k * s1 * s1, r1)
    phi = np.where(p_lo > slack, phi1, np.where(p_hi < -slack, phi0, g + h))
    return np.minimum(na + h, phi)


def radial_bound(na: Array, a: Array, b: Array, k: Array, eps: Array, smax: Array) -> Array:
    """Certified upper bound of ``sup_{0 <= s <= smax} min(na, (a + b s) / rho) + k s^2 / rho``,
    ``rho = sqrt(eps^2 + s^2)`` (element-wise over boxes; see the module docstring).

    Parameters
    ----------
    na : ndarray
        Upper bound of ``||[C | L]||`` (1/s^2 per unit of ``||z||``).
    a : ndarray
        Upper bound of ``|c0|`` (rad/s^2).
    b : ndarray
        Upper bound of ``||L||``.
    k : ndarray
        Upper bound of the quadratic coefficient ``||M^{-1}|| p1 |sin q2| kappa``.
    eps : ndarray
        Lower bound of ``|e|`` (m), >= 0.
    smax : ndarray
        Upper bound of ``sqrt(R^2 - |e|^2)``, >= 0.

    Returns
    -------
    ndarray
        The bound, one per box (``inf`` where an input is ``inf`` or NaN).
    """
    na, a, b, k, eps, smax = (np.atleast_1d(np.asarray(x, float)) for x in (na, a, b, k, eps, smax))
    na, a, b, k, eps, smax = np.broadcast_arrays(na, a, b, k, eps, smax)
    bad = ~(np.isfinite(na) & np.isfinite(a) & np.isfinite(b) & np.isfinite(k))
    bad |= ~(np.isfinite(eps) & np.isfinite(smax))
    z = np.zeros_like(na)
    na, a, b, k = (np.where(bad, z, np.maximum(x, 0.0)) for x in (na, a, b, k))
    eps, smax = np.where(bad, z, np.maximum(eps, 0.0)), np.where(bad, z, np.maximum(smax, 0.0))
    eps = np.where(eps < TINY, 0.0, eps)  # smaller eps: a larger bound (F decreases in eps)
    e2 = eps * eps
    # first cells: uniform in asinh(s / scale), so fine near s ~ eps and geometric beyond
    scale = np.maximum(np.maximum(eps, 1e-6 * smax), TINY)
    u = np.arcsinh(smax / scale)
    j = np.arange(CELLS + 1) / CELLS
    grid = scale[:, None] * np.sinh(u[:, None] * j[None])
    grid = np.minimum(np.maximum.accumulate(grid, axis=1), smax[:, None])
    grid[:, 0], grid[:, -1] = 0.0, smax
    s0, s1 = grid[:, :-1], grid[:, 1:]
    col = (na[:, None], a[:, None], b[:, None], k[:, None], e2[:, None])
    val = _cell(*col, s0, s1)
    rest = np.full(len(na), -np.inf)
    rows = np.arange(len(na))[:, None]
    sub = np.arange(CELLS // KEEP + 1) / (CELLS // KEEP)
    for _ in range(ROUNDS):
        top = np.argpartition(-val, KEEP - 1, axis=1)[:, :KEEP]
        mask = np.ones(val.shape, bool)
        mask[rows, top] = False
        rest = np.maximum(rest, np.where(mask, val, -np.inf).max(axis=1))
        lo, hi = s0[rows, top], s1[rows, top]  # (m, KEEP)
        pts = lo[..., None] + (hi - lo)[..., None] * sub  # (m, KEEP, n + 1)
        pts[..., 0], pts[..., -1] = lo, hi
        pts = np.minimum(np.maximum.accumulate(pts, axis=2), hi[..., None])
        s0 = pts[..., :-1].reshape(len(na), -1)
        s1 = pts[..., 1:].reshape(len(na), -1)
        val = _cell(*col, s0, s1)
    out = np.maximum(rest, val.max(axis=1))
    return np.where(bad, np.inf, out * (1 + INFLATE) + ABS_SLACK)
