"""Certified forward invariance (robotfb.theorem.invariance): the reach band against the
singular values of J computed by numpy on a dense q2 grid, R' against a dense sampling of the
path, and the verdicts: the issue's witness start is not certified, a start on the path is."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robotfb.config import RunConfig, load_config
from robotfb.sim.build import build
from robotfb.theorem import certified as C
from robotfb.theorem import check_region, invariance

FLOOR = 0.1055


@pytest.fixture(scope="module")
def plant():
    s = build(load_config("examples/theorem_gains.toml"))
    return check_region.plant2(s, 1.0), s


def _sigma_and_reach(s, q2):
    m = s.blocks.plant
    sig = np.array([np.linalg.svd(m.kinematics(np.array([0.3, a]))[1], compute_uv=False)[-1]
                    for a in q2])  # fmt: skip
    reach = np.sqrt(m.l1**2 + m.l2**2 + 2 * m.l1 * m.l2 * np.cos(q2))
    return sig, reach


def test_reach_band_holds_only_good_configurations(plant):
    p, s = plant
    r_in, r_out = invariance.reach_band(p, FLOOR)
    q2 = np.linspace(1e-6, math.pi - 1e-6, 4001)
    sig, reach = _sigma_and_reach(s, q2)
    inside = (reach > r_in) & (reach < r_out)
    assert inside.any() and np.all(sig[inside] >= FLOOR)  # sound
    # and nearly tight: just outside the band sigma is below the floor
    assert sig[reach > r_out + 2e-3].max() < FLOOR and sig[reach < r_in - 2e-3].max() < FLOOR


def test_largest_radius_against_dense_sampling(plant):
    p, s = plant
    band = invariance.reach_band(p, FLOOR)
    lo, hi = invariance.largest_radius(p, 20 * math.pi, band)
    t = np.linspace(0.0, 20 * math.pi, 200_001)
    xd = s.blocks.trajectory.derivatives(t, 0)[0]
    r = np.hypot(xd[0], xd[1])
    sampled = float(np.minimum(r - band[0], band[1] - r).min())
    assert lo <= sampled <= lo + 1e-4 and hi >= sampled - 1e-9


def test_issue_witness_start_is_not_certified(plant):
    """The issue's witness (t = 36.65 s, q = (1.850, 0.400), V = 0.638 < V(0)) lies in the
    sublevel set with ||e|| beyond R': invariance is not certified for that start (the whole
    check's INCONCLUSIVE verdict: tests/test_examples.py)."""
    p, s = plant
    ic = s.initial
    g = s.blocks.gains
    v0 = C.initial_values(p, ic.q0, ic.dq0, ic.qh0, ic.y0, g.Ko1, g.Ko3)["V0"]
    floor = 0.99 * 0.1065290603
    inv = invariance.check(p, 20 * math.pi, floor, v0[1])
    assert not inv.certified and "not certified" in inv.reason()
    xd = s.blocks.trajectory.derivatives(36.65, 0)[0]
    x, _ = s.blocks.plant.kinematics(np.array([1.850, 0.400]))
    e = float(np.linalg.norm(xd - x))
    assert inv.r_prime[0] < e <= math.sqrt(2 * 0.638) < inv.e_bound
    assert v0[0] == pytest.approx(0.9716, abs=1e-4)


def test_start_on_the_path_is_certified():
    """q0 = qd(0) with the observer at rest: V(0) is small, E <= R' with the floor 0.2 (the
    whole check's PASS: tests/test_cli.py::test_check_gains_suggest_then_pass_exit_0)."""
    s = build(
        RunConfig.model_validate(
            {"initial": {"q0": [0.013970666831298884, 1.724174767533789],
                         "observer_init": "at-rest"}}
        )
    )  # fmt: skip
    p = check_region.plant2(s, 1.0)
    ic, g = s.initial, s.blocks.gains
    v0 = C.initial_values(p, ic.q0, ic.dq0, ic.qh0, ic.y0, g.Ko1, g.Ko3)["V0"]
    inv = invariance.check(p, 20 * math.pi, 0.2, v0[1])
    assert inv.certified and inv.reason() is None
    assert inv.e_bound == pytest.approx(0.0642, abs=1e-4) and inv.r_prime[0] > 0.22


def test_tolerance_follows_effort_and_can_be_set():
    assert check_region.tolerances(1.0) == check_region.TOLS
    assert check_region.tolerances(4.0) == (check_region.TOLS[0] / 4, check_region.TOLS[1] / 4)
    assert check_region.tolerances(4.0, 1e-4) == (1e-4, 1e-4)
