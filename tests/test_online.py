"""The online accumulators (robotfb.sim.online) against the same quantities computed with numpy
from a run's full recorded series, and the kernel on samples written here."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robotfb import simulate
from robotfb.sim import online


@pytest.fixture(scope="module")
def run():
    """12 s, every sample recorded, noisy readings: the transient split at 10 s is crossed."""
    noisy = {"counts_per_rev": 4096, "noise_std": 1e-4, "seed": 3}
    return simulate({"sensing": noisy, "simulation": {"duration": 12.0}})


def test_every_accumulator_equals_the_series(run):
    v = run.online
    e2 = np.sum(run.e**2, axis=1)
    qt = np.linalg.norm(run.q - run.qh, axis=1)
    ve = np.linalg.norm(run.dqh - run.dq, axis=1)
    early = run.t < online.TRANSIENT
    assert v["count"] == run.t.size == 12001
    assert v["t_last"] == pytest.approx(12.0)
    assert v["max_e"] == pytest.approx(np.sqrt(e2).max(), rel=1e-14)
    assert v["final_e"] == pytest.approx(math.sqrt(e2[-1]), rel=1e-14)
    assert v["sum_e2"] == pytest.approx(e2.sum(), rel=1e-12)
    assert v["max_qt"] == pytest.approx(qt.max(), rel=1e-14)
    assert v["final_qt"] == pytest.approx(qt[-1], rel=1e-14)
    assert v["sum_ve2"] == pytest.approx(np.sum(ve**2), rel=1e-12)
    assert v["max_ve"] == pytest.approx(ve.max(), rel=1e-14)
    assert v["n_tr"] == early.sum() and v["n_rest"] == (~early).sum()
    assert v["sum_e2_tr"] == pytest.approx(e2[early].sum(), rel=1e-12)
    assert v["sum_e2_rest"] == pytest.approx(e2[~early].sum(), rel=1e-12)
    assert v["tv"] == pytest.approx(np.abs(np.diff(run.tau, axis=0)).sum(), rel=1e-12)
    assert v["max_tau"] == pytest.approx(np.abs(run.tau).max(), rel=1e-15)
    assert v["sum_tau2"] == pytest.approx(np.sum(run.tau**2), rel=1e-12)
    np.testing.assert_allclose(run.e2_cumulative, np.cumsum(e2), rtol=1e-12)


def test_the_kernel_on_two_samples_written_here():
    O = online.online(2)
    z = np.zeros(2)
    online.update(O, 0.0, np.array([3.0, 4.0]), np.array([1.0, 0.0]), z, z, z,
                  np.array([2.0, -1.0]), 1.0)  # fmt: skip
    online.update(O, 1.5, np.array([0.0, 1.0]), z, z, np.ones(2), np.zeros(2),
                  np.array([-1.0, 1.0]), 1.0)  # fmt: skip
    v = online.values(O)
    assert (v["count"], v["t_last"], v["max_e"], v["final_e"], v["sum_e2"]) == (2, 1.5, 5, 1, 26)
    assert (v["max_qt"], v["final_qt"], v["sum_ve2"], v["max_ve"]) == (1, 0, 2, math.sqrt(2))
    assert (v["sum_e2_tr"], v["n_tr"], v["sum_e2_rest"], v["n_rest"]) == (25, 1, 1, 1)
    assert (v["tv"], v["max_tau"], v["sum_tau2"]) == (5, 2, 7)  # tv: |-1-2| + |1+1|
