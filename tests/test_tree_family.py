"""The tree family's allocation-free singular values (the stop rule of the compiled driver)
against LAPACK's SVD."""

import numpy as np
import pytest

from robotfb.robots.tree_family import extreme_singular_values


@pytest.mark.parametrize(("mt", "n"), [(6, 6), (6, 7), (3, 5), (2, 2), (6, 9)])
def test_extreme_singular_values_equal_lapack(mt, n):
    rng = np.random.default_rng(mt * 10 + n)
    for k in range(60):
        J = rng.normal(size=(mt, n))
        if k % 2:  # graded: cond up to 1e6, beyond the stop rule's threshold of 1e4
            U, _, Vt = np.linalg.svd(J, full_matrices=False)
            J = (U * np.logspace(0, -6, mt)) @ Vt
        big, small = extreme_singular_values(J, np.zeros((mt, n)))
        sv = np.linalg.svd(J, compute_uv=False)
        assert big == pytest.approx(sv[0], rel=1e-12)
        assert small == pytest.approx(sv[-1], rel=1e-10)


def test_rank_deficient_gives_zero():
    big, small = extreme_singular_values(np.array([[1.0, 0, 0], [0, 0, 0]]), np.zeros((2, 3)))
    assert big == 1.0 and small == 0.0
