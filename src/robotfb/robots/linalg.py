"""Small dense linear algebra for the robot kernels, compiled by numba: Cholesky factorisation
and solve (the forward dynamics (12) and the singularity bound of the cond(J) stop rule), LU
with partial pivoting (the controller's J^{-1} b of (37) and its damped pseudo-inverse), the
singular values of a wide matrix by one-sided Jacobi, and the cond(J) stop rule itself.

The stop rule ``sigma_min <= sigma_max / max_cond`` is :func:`singular_rule` (over the extreme
singular values; every robot family's ``near_singular`` ends in it) and :func:`near_singular`
(over J: a Cholesky bound, then :func:`singular_values`), the family kernel of URDF robots.
Python code (the adapter of robots without kernels, the check of q(0), hints) calls
:func:`singularity`: the same rule on LAPACK's singular values, with nothing to compile.

Each returns False (or reports it) when the factorisation fails, so that a mass matrix that is
not positive definite or an exactly singular J stops a run instead of giving garbage.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from robotfb.kernels import kernel


@kernel
def cholesky(A, n):
    """``A[:n, :n] = L L^T`` in place (L in the lower triangle); False when ``A`` is not
    positive definite."""
    for j in range(n):
        d = A[j, j]
        for k in range(j):
            d -= A[j, k] * A[j, k]
        if not d > 0.0:
            return False
        d = math.sqrt(d)
        A[j, j] = d
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= A[i, k] * A[j, k]
            A[i, j] = s / d
    return True


@kernel
def cholesky_subst(L, n, b, x):
    """``x = (L L^T)^{-1} b`` for the factor ``L`` of :func:`cholesky` (its lower triangle),
    ``b`` and ``x`` of size ``n`` (may not be the same array)."""
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * x[k]
        x[i] = s / L[i, i]
    for i in range(n - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, n):
            s -= L[k, i] * x[k]
        x[i] = s / L[i, i]


@kernel
def cholesky_solve(M, b, x):
    """``x = M^{-1} b`` for symmetric positive definite ``M`` (overwritten by its factor);
    False (x not written) when ``M`` is not positive definite."""
    n = b.size
    if not cholesky(M, n):
        return False
    cholesky_subst(M, n, b, x)
    return True


@kernel
def lu_factor(A, n, piv):
    """``A[:n, :n] = P L U`` in place by partial pivoting (LAPACK dgetrf's algorithm): U in the
    upper triangle, the multipliers of L below it, the row swapped with row k in ``piv[k]``.
    Returns False when ``A`` is exactly singular."""
    for k in range(n):
        p = k
        big = abs(A[k, k])
        for i in range(k + 1, n):
            if abs(A[i, k]) > big:
                big = abs(A[i, k])
                p = i
        if big == 0.0:
            return False
        piv[k] = p
        if p != k:
            for c in range(n):
                A[k, c], A[p, c] = A[p, c], A[k, c]
        for i in range(k + 1, n):
            f = A[i, k] / A[k, k]
            A[i, k] = f
            for c in range(k + 1, n):
                A[i, c] -= f * A[k, c]
    return True


@kernel
def lu_subst(A, n, piv, b, x):
    """``x = A^{-1} b`` from the factor of :func:`lu_factor` (dgetrs); ``b`` is overwritten."""
    for k in range(n):
        p = piv[k]
        if p != k:
            b[k], b[p] = b[p], b[k]
    for k in range(n):
        for i in range(k + 1, n):
            b[i] -= A[i, k] * b[k]
    for i in range(n - 1, -1, -1):
        s = b[i]
        for c in range(i + 1, n):
            s -= A[i, c] * x[c]
        x[i] = s / A[i, i]


@kernel
def singular_values(J, Jt):
    """``(sigma_max, sigma_min)`` of J (m x n, m <= n) by one-sided Jacobi rotations (Hestenes)
    on the columns of ``Jt = J^T`` (scratch, n x m): high relative accuracy, no allocation."""
    mt, n = J.shape
    for r in range(mt):
        for i in range(n):
            Jt[i, r] = J[r, i]
    for _ in range(60):
        rotated = False
        for p in range(mt - 1):
            for q in range(p + 1, mt):
                a = b = g = 0.0
                for i in range(n):
                    a += Jt[i, p] * Jt[i, p]
                    b += Jt[i, q] * Jt[i, q]
                    g += Jt[i, p] * Jt[i, q]
                if abs(g) <= 1e-17 * math.sqrt(a * b) or g == 0.0:
                    continue
                rotated = True
                zeta = (b - a) / (2.0 * g)
                t = (1.0 if zeta >= 0 else -1.0) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
                c = 1.0 / math.sqrt(1.0 + t * t)
                s = c * t
                for i in range(n):
                    x, y = Jt[i, p], Jt[i, q]
                    Jt[i, p] = c * x - s * y
                    Jt[i, q] = s * x + c * y
        if not rotated:
            break
    big, small = 0.0, math.inf
    for r in range(mt):
        s2 = 0.0
        for i in range(n):
            s2 += Jt[i, r] * Jt[i, r]
        sv = math.sqrt(s2)
        big = max(big, sv)
        small = min(small, sv)
    return big, small


@kernel
def singular_rule(big, small, max_cond, info):
    """The cond(J) stop rule on the extreme singular values ``big >= small``: True when
    ``small <= big / max_cond``, with ``info[0:2] = (cond(J), sigma_min)`` (cond = inf when
    ``small`` is 0)."""
    if small <= big / max_cond:
        info[0] = big / small if small > 0 else math.inf
        info[1] = small
        return True
    return False


@kernel
def near_singular(J, max_cond, A, L2, Jt, info):
    """:func:`singular_rule` on J (m x n, m <= n); scratch ``A`` (m x >= m), ``L2`` (m x m)
    and ``Jt`` (n x m).

    The singular values come from :func:`singular_values` (one-sided Jacobi), which runs only
    when the cheap bound ``cond(J)^2 <= ||J J^T||_F ||(J J^T)^{-1}||_F`` (Cholesky) does not
    already show the condition number below ``max_cond``.
    """
    mt, n = J.shape
    fro = 0.0
    for r in range(mt):  # the lower triangle of J J^T (all that the Cholesky reads)
        for c in range(r + 1):
            s = 0.0
            for i in range(n):
                s += J[r, i] * J[c, i]
            A[r, c] = s
            fro += s * s if c == r else 2.0 * s * s
    fro = math.sqrt(fro)
    ok = cholesky(A, mt)  # J J^T = L L^T
    if ok:
        # L^-1 (lower triangle) into L2
        for c in range(mt):
            for r in range(c, mt):
                s = 1.0 if r == c else 0.0
                for k in range(c, r):
                    s -= A[r, k] * L2[k, c]
                L2[r, c] = s / A[r, r]
        inv = 0.0  # ||(J J^T)^-1||_F^2 = ||L^-T L^-1||_F^2 (symmetric: c <= r, twice)
        for r in range(mt):
            for c in range(r + 1):
                s = 0.0
                for k in range(r, mt):
                    s += L2[k, r] * L2[k, c]
                inv += s * s if c == r else 2.0 * s * s
        if fro * math.sqrt(inv) < max_cond * max_cond * (1.0 - 1e-9):
            return False
    big, small = singular_values(J, Jt)
    return singular_rule(big, small, max_cond, info)


def singular_values_of(J: NDArray[np.float64]) -> NDArray[np.float64]:
    """Singular values of ``J``, largest first, from Python: LAPACK dgesdd without vectors
    (scipy's direct wrapper: about 4 us for 6x6 against 11 us for ``np.linalg.svd``; nothing
    to compile, where a first call of :func:`singular_values` compiles for seconds)."""
    from scipy.linalg import lapack

    J = np.asarray(J, dtype=float)
    _, s, _, info = lapack.dgesdd(J, compute_uv=0)
    return s if info == 0 else np.linalg.svd(J, compute_uv=False)


def singularity(J: NDArray[np.float64], max_cond: float) -> tuple[float, float] | None:
    """The cond(J) stop rule from Python: :func:`singular_rule` (its Python function, the same
    source) on :func:`singular_values_of`.

    Parameters
    ----------
    J : ndarray, (m, n)
        A task Jacobian.
    max_cond : float
        ``[stop] max_condition``.

    Returns
    -------
    tuple of float or None
        ``(cond(J), sigma_min)`` when J is near singular (``sigma_min <= sigma_max /
        max_cond``; a J with a non-finite entry counts as singular, cond inf), else None.
    """
    if not np.all(np.isfinite(J)):
        return math.inf, 0.0
    s = singular_values_of(J)
    info = np.zeros(2)
    if singular_rule.py_func(float(s[0]), float(s[-1]), float(max_cond), info):
        return float(info[0]), float(info[1])
    return None


def condition(J: NDArray[np.float64]) -> float:
    """``cond(J) = sigma_max / sigma_min`` (inf when singular) by :func:`singular_values_of`."""
    s = singular_values_of(J)
    return float(s[0] / s[-1]) if s[-1] > 0 else math.inf
