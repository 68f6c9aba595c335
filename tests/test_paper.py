"""The paper trajectory: its derivative is (64); derivatives agree with finite differences."""

import math

import numpy as np
import pytest

from robotfb.trajectories.paper import PaperTrajectory, SinusoidOptions


def test_velocity_is_eq64():
    tr = PaperTrajectory()
    for t in (0.0, 1.3, 17.0, 59.9):
        _, xd1 = tr.derivatives(t, 1)
        np.testing.assert_allclose(
            xd1, [-0.05 * math.sin(0.1 * t), 0.04 * math.cos(0.2 * t)], atol=1e-15
        )


def test_position_is_documented_choice():
    xd = PaperTrajectory().derivatives(2.0, 0)[0]
    np.testing.assert_allclose(xd, [0.5 * math.cos(0.2), 0.6 + 0.2 * math.sin(0.4)])


@pytest.mark.parametrize("k", [1, 2, 3])
def test_derivatives_against_finite_differences(k):
    tr = PaperTrajectory()
    t, h = 7.3, 1e-4
    lo, hi = tr.derivatives(t - h, k - 1)[k - 1], tr.derivatives(t + h, k - 1)[k - 1]
    np.testing.assert_allclose(tr.derivatives(t, k)[k], (hi - lo) / (2 * h), rtol=1e-6, atol=1e-12)


def test_vectorised_matches_scalar():
    tr = PaperTrajectory()
    ts = np.linspace(0, 60, 7)
    many = tr.derivatives(ts, 3)
    for j, t in enumerate(ts):
        for a, b in zip(many, tr.derivatives(t, 3), strict=True):
            np.testing.assert_allclose(a[:, j], b)


def test_options_length_mismatch():
    with pytest.raises(ValueError, match="same length"):
        SinusoidOptions(center=(0.0,), amplitude=(0.1, 0.2), omega=(1.0, 1.0), phase=(0.0, 0.0))
