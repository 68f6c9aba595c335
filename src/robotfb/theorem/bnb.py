"""Branch-and-bound for a certified bracket ``[lower, upper]`` of a supremum over a box.

The objective supplies, for a batch of boxes, a certified upper bound of the supremum over each
box (``-inf`` for a box that lies outside the region, ``inf`` or NaN when unknown) and the value
at an admissible point of each box (``-inf`` when the point is not admissible) with the data that
rebuilds that point (the witness). Best first: every round bisects, along its widest (scaled)
side, the ``batch`` boxes of largest upper bound; boxes whose upper bound cannot beat the best
value by more than the tolerance are dropped. It stops when no box is left, the boxes are smaller
than ``min_width`` or the box budget is spent. Whatever happens, ``upper`` is the largest upper
bound of every box dropped or left, so ``lower <= sup <= upper`` always holds; ``converged``
says whether the tolerance was reached.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from robotfb.robots.base import Array

Objective = Callable[[Array, Array], tuple[Array, Array, Array]]


@dataclass
class BBResult:
    """A certified bracket of a supremum and the point that attains ``lower``."""

    lower: float
    upper: float
    witness: Array | None
    boxes: int
    converged: bool
    starts: list[Array]  # best point of each round (starts for a local refinement)


def branch_and_bound(
    fn: Objective,
    lo: Array,
    hi: Array,
    scale: Array,
    *,
    tol: float,
    max_boxes: int,
    batch: int = 4096,
    min_width: float = 1e-7,
    progress: Callable[[int, int], None] | None = None,
) -> BBResult:
    """Bracket ``sup f`` over the union of the boxes ``[lo_i, hi_i]`` (arrays of shape (m, d)).

    Parameters
    ----------
    fn : callable
        ``fn(lo, hi) -> (upper, value, witness)``, see the module docstring.
    lo, hi : ndarray
        Initial boxes.
    scale : ndarray
        Per-dimension weights of the widths when choosing the side to bisect.
    tol : float
        Relative gap ``(upper - lower) / lower`` at which a box is no longer refined.
    max_boxes : int
        Budget of box evaluations.
    batch : int
        Boxes bisected per round.
    min_width : float
        Boxes whose scaled sides are all below it are not split further.
    progress : callable, optional
        Called as ``progress(boxes_evaluated, max_boxes)`` after every round.
    """
    best, wit = -math.inf, None
    dropped = -math.inf
    done = 0
    pool_lo, pool_hi, pool_ub = lo[:0], hi[:0], np.empty(0)
    starts: list[Array] = []
    while True:
        ub, val, w = fn(lo, hi)
        done += len(lo)
        ub = np.where(np.isnan(ub), math.inf, ub)
        if len(val):
            i = int(np.argmax(val))
            if val[i] > -math.inf:
                starts.append(np.array(w[i]))
            if val[i] > best:
                best, wit = float(val[i]), np.array(w[i])
        inside = ub > -math.inf
        pool_lo = np.vstack([pool_lo, lo[inside]])
        pool_hi = np.vstack([pool_hi, hi[inside]])
        pool_ub = np.concatenate([pool_ub, ub[inside]])
        thr = best + tol * abs(best) if best > -math.inf else -math.inf
        drop = pool_ub <= thr
        if drop.any():
            dropped = max(dropped, float(pool_ub[drop].max()))
            pool_lo, pool_hi, pool_ub = pool_lo[~drop], pool_hi[~drop], pool_ub[~drop]
        sw = (pool_hi - pool_lo) * scale
        small = sw.max(axis=1) < min_width if len(sw) else np.zeros(0, bool)
        if small.any():
            dropped = max(dropped, float(pool_ub[small].max()))
            keep = ~small
            pool_lo, pool_hi, pool_ub, sw = pool_lo[keep], pool_hi[keep], pool_ub[keep], sw[keep]
        if progress is not None:
            progress(min(done, max_boxes), max_boxes)
        if len(pool_ub) == 0 or done + 2 * min(batch, len(pool_ub)) > max_boxes:
            break
        m = min(batch, len(pool_ub))
        top = np.argpartition(-pool_ub, m - 1)[:m] if m < len(pool_ub) else np.arange(m)
        rest = np.ones(len(pool_ub), bool)
        rest[top] = False
        lo, hi, sws = pool_lo[top].copy(), pool_hi[top].copy(), sw[top]
        pool_lo, pool_hi, pool_ub = pool_lo[rest], pool_hi[rest], pool_ub[rest]
        k = np.argmax(sws, axis=1)
        rows = np.arange(m)
        mid = 0.5 * (lo[rows, k] + hi[rows, k])
        lo2, hi2 = lo.copy(), hi.copy()
        hi[rows, k] = mid
        lo2[rows, k] = mid
        lo, hi = np.vstack([lo, lo2]), np.vstack([hi, hi2])
    converged = len(pool_ub) == 0 and not (dropped > thr)
    if len(pool_ub):
        dropped = max(dropped, float(pool_ub.max()))
    lower = best if best > -math.inf else 0.0
    return BBResult(lower, max(dropped, lower), wit, done, converged, starts)
