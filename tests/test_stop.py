"""The stop rules (robotfb.sim.stop): each kernel on states written here, and each rule's code
met by a run."""

from __future__ import annotations

import numpy as np
import pytest

from robotfb import simulate
from robotfb.sim import stop


def _check(q, v, st, bound=10.0):
    info = np.zeros(2)
    return stop.check_state(np.array(q, float), np.array(v, float), np.array(st, float), bound,
                            info), info  # fmt: skip


def test_finite():
    assert stop.finite(np.array([1.0, -2.0]))
    for bad in (np.nan, np.inf, -np.inf):
        assert not stop.finite(np.array([1.0, bad]))


def test_check_state_rules_in_order():
    assert _check([1, 2], [3, 4], [5])[0] == stop.OK
    assert _check([1, 2], [3, 4], [10])[0] == stop.OK  # at the bound: not beyond
    assert _check([np.nan, 20], [np.inf, 20], [np.nan])[0] == stop.NONFINITE_PLANT
    assert _check([20, 1], [20, 1], [np.inf])[0] == stop.NONFINITE_OBS
    assert _check([20, 1], [11, 1], [30])[0] == stop.DQ_BOUND  # |q'| before |q|
    assert _check([-20, 1], [1, 1], [30])[0] == stop.Q_BOUND  # |q| before the observer
    code, info = _check([1, 1], [1, 1], [3, -30, 12])
    assert code == stop.OBS_BOUND and info[0] == 30.0


def test_every_code_has_a_rule_name():
    codes = {c for c in range(9) if c != stop.OK}
    assert set(stop.RULES) == codes and len(set(stop.RULES.values())) == len(codes)


UNSTABLE = {"gains": {"Ko1": 1000}, "simulation": {"dt": 0.01, "duration": 5}}
SINGULAR = {
    "trajectory": {"name": "paper", "center": [0.0, 1.05]},
    "observer": {"name": "kalman"},
    "simulation": {"duration": 20},
}


@pytest.mark.parametrize(("cfg", "cause"), [(UNSTABLE, "beyond bound"), (SINGULAR, "Jacobian")])
def test_a_run_stops_with_the_rules_cause(cfg, cause):
    r = simulate(cfg)
    assert not r.completed and cause in r.stop_cause
    assert r.stop_time is not None and r.stop_time < r.config["simulation"]["duration"]
