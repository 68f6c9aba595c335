"""The small dense linear algebra kernels (robotfb.robots.linalg) against numpy/LAPACK, and the
cond(J) stop rule, written once, as every family and the Python code take it."""

import math

import numpy as np
import pytest

from robotfb.robots import linalg
from robotfb.robots.adapter import python_family
from robotfb.robots.planar2 import Planar2
from robotfb.robots.planar2 import near_singular as planar2_near_singular

MAX_COND = 1e4
#: grid points whose condition number (by LAPACK's SVD) lies within this relative distance of
#: the threshold are skipped: there the last bits of either SVD decide the comparison, and two
#: correct algorithms may disagree (the one-sided Jacobi and LAPACK agree to about 1e-13)
MARGIN = 1e-9


def jacobians(m, n, seed):
    """Jacobians whose condition number sweeps 1 .. 1e6 across the threshold (61 points,
    1e4 = MAX_COND among them), each with LAPACK's decision ``sigma_min <= sigma_max /
    MAX_COND``; points within MARGIN of the threshold are left out."""
    rng = np.random.default_rng(seed)
    out = []
    for cond in np.geomspace(1.0, 1e6, 61):
        U, _ = np.linalg.qr(rng.normal(size=(m, m)))
        V, _ = np.linalg.qr(rng.normal(size=(n, n)))
        sv = np.geomspace(1.0, 1.0 / cond, m) * rng.uniform(0.1, 10)
        J = np.ascontiguousarray(U @ np.diag(sv) @ V[:m])
        s = np.linalg.svd(J, compute_uv=False)
        if abs(s[0] / s[-1] / MAX_COND - 1.0) <= MARGIN:
            continue
        out.append((J, s, bool(s[-1] <= s[0] / MAX_COND)))
    assert len(out) >= 59, "the margin leaves out at most the points at the threshold"
    assert 15 < sum(e for *_, e in out) < 40  # both decisions are tested
    return out


@pytest.mark.parametrize(("m", "n"), [(2, 2), (3, 5), (6, 6), (6, 7)])
def test_singularity_rule_equals_the_svd_rule(m, n):
    """The compiled loop's stop rule (a Cholesky bound first, then the one-sided Jacobi
    singular values of :func:`linalg.singular_values` when the bound does not decide) takes
    LAPACK's decision ``sigma_min <= sigma_max / max_cond`` on Jacobians whose condition number
    straddles the threshold (away from it by MARGIN), and reports LAPACK's cond(J) and
    sigma_min; so does :func:`linalg.singularity` (the same rule from Python, on LAPACK's
    singular values)."""
    A, L2, Jt, info = np.zeros((m, max(m, n))), np.zeros((m, m)), np.zeros((n, m)), np.zeros(2)
    for J, s, expected in jacobians(m, n, m * 10 + n):
        info[:] = 0.0
        assert linalg.near_singular(J, MAX_COND, A, L2, Jt, info) == expected, s[0] / s[-1]
        hit = linalg.singularity(J, MAX_COND)
        assert (hit is not None) == expected
        if expected:
            assert info[0] == pytest.approx(s[0] / s[-1], rel=1e-9)
            assert info[1] == pytest.approx(s[-1], rel=1e-9)
            assert hit == pytest.approx((s[0] / s[-1], s[-1]), rel=1e-12)


def test_planar2_closed_form_takes_the_svd_rule():
    """planar2's closed-form singular values of a 2x2 J, through the same rule."""
    P, W = Planar2().params, Planar2().work()
    info = np.zeros(2)
    for J, s, expected in jacobians(2, 2, 5):
        info[:] = 0.0
        assert planar2_near_singular(P, W, J, MAX_COND, info) == expected
        if expected:
            assert info[0] == pytest.approx(s[0] / s[-1], rel=1e-9)
            assert info[1] == pytest.approx(s[-1], rel=1e-9)


def test_python_family_takes_the_svd_rule_and_refuses_nonfinite_j():
    """The adapter of robots without kernels: the same rule, and a J with a NaN is singular."""
    fam, P, W = python_family(Planar2())
    info = np.zeros(2)
    for J, _, expected in jacobians(3, 5, 9):
        assert fam.near_singular(P, W, J, MAX_COND, info) == expected
    J = np.eye(2)
    J[0, 1] = np.nan
    assert fam.near_singular(P, W, J, MAX_COND, info)
    assert info[0] == math.inf and info[1] == 0.0


def test_singular_rule_at_an_exactly_singular_j():
    info = np.zeros(2)
    assert linalg.singular_rule(2.0, 0.0, MAX_COND, info)
    assert info[0] == math.inf and info[1] == 0.0
    assert not linalg.singular_rule(2.0, 1.0, MAX_COND, info)
    assert linalg.singularity(np.array([[1.0, 2.0], [2.0, 4.0]]), MAX_COND) is not None


def test_singular_values_and_condition_equal_numpy():
    """The one-sided Jacobi kernel and the LAPACK wrapper against numpy's SVD."""
    rng = np.random.default_rng(3)
    for m, n in ((2, 2), (3, 3), (6, 6), (6, 7), (3, 5)):
        J = rng.normal(size=(m, n))
        s = np.linalg.svd(J, compute_uv=False)
        big, small = linalg.singular_values(J, np.zeros((n, m)))
        assert big == pytest.approx(s[0], rel=1e-13) and small == pytest.approx(s[-1], rel=1e-12)
        np.testing.assert_allclose(linalg.singular_values_of(J), s, rtol=1e-12)
        assert linalg.condition(J) == pytest.approx(s[0] / s[-1], rel=1e-12)
        assert linalg.condition(J.T) == pytest.approx(s[0] / s[-1], rel=1e-12)
    assert linalg.condition(np.zeros((2, 3))) == math.inf


def test_lu_and_cholesky_solves_equal_numpy():
    rng = np.random.default_rng(4)
    for n in (2, 3, 6, 7):
        A = rng.normal(size=(n, n))
        b = rng.normal(size=n)
        F, piv, x = A.copy(), np.zeros(n, dtype=np.int64), np.zeros(n)
        assert linalg.lu_factor(F, n, piv)
        linalg.lu_subst(F, n, piv, b.copy(), x)
        np.testing.assert_allclose(x, np.linalg.solve(A, b), rtol=1e-10)
        S = A @ A.T + np.eye(n)
        y = np.zeros(n)
        assert linalg.cholesky_solve(S.copy(), b, y)
        np.testing.assert_allclose(y, np.linalg.solve(S, b), rtol=1e-10)
    assert not linalg.lu_factor(np.zeros((3, 3)), 3, np.zeros(3, dtype=np.int64))
    assert not linalg.cholesky_solve(-np.eye(2), np.ones(2), np.zeros(2))
