"""The observer's initial state in its own options, and the older [initial] keys still read."""

from __future__ import annotations

import numpy as np
import pytest

from robotfb import simulate
from robotfb.config import RunConfig
from robotfb.errors import ConfigError
from robotfb.sim.build import build


def test_observer_options_hold_the_initial_state():
    old = build(RunConfig.model_validate({"initial": {"observer_init": "at-rest"}}))
    new = build(RunConfig.model_validate({"observer": {"name": "model-free", "start": "at-rest"}}))
    np.testing.assert_array_equal(old.initial.qh0, new.initial.qh0)
    np.testing.assert_array_equal(old.initial.y0, new.initial.y0)
    np.testing.assert_array_equal(
        new.initial.y0, -new.blocks.gains.Kc * new.initial.q0
    )  # qh'(0) = 0
    assert new.initial.rule == "at-rest ([observer] start)"
    assert old.initial.rule == "at-rest ([initial] observer_init)"
    a = simulate({"initial": {"qh0": 0.3, "y0": [0.1, 0.2]}, "simulation": {"duration": 0.5}})
    b = simulate({"observer": {"name": "model-free", "qh0": 0.3, "y0": [0.1, 0.2]},
                  "simulation": {"duration": 0.5}})  # fmt: skip
    np.testing.assert_array_equal(a.e, b.e)
    assert b.settings["initial"]["observer start"] == "given ([initial] observer_init)"


def test_observer_options_win_over_initial_and_are_checked():
    s = build(RunConfig.model_validate({"initial": {"qh0": 0.1},
                                        "observer": {"name": "high-gain", "qh0": 0.2,
                                                     "vh0": [1.0, 2.0]}}))  # fmt: skip
    np.testing.assert_array_equal(s.initial.qh0, [0.2, 0.2])
    np.testing.assert_array_equal(s.initial.y0, [1.0, 2.0])
    with pytest.raises(ConfigError, match=r"\[observer -> qh0\]"):
        build(RunConfig.model_validate({"observer": {"name": "model-free", "qh0": [1, 2, 3]}}))


def test_a_build_cache_builds_a_urdf_robot_once_with_its_parameters_once():
    from robotfb.config import RobotSection
    from robotfb.sim.build import BuildCache, build_robot

    cache = BuildCache()
    sec = RobotSection.model_validate({"name": "ur5"})
    r1 = build_robot(sec, cache=cache)
    assert build_robot(RobotSection.model_validate({"name": "ur5"}), cache=cache) is r1
    other = build_robot(
        RobotSection.model_validate({"name": "ur5", "mass_scale": 1.5}), cache=cache
    )
    assert other is not r1 and len(cache.robots) == 2
    assert build_robot(sec) is not r1  # no cache: a new robot
    assert r1.params is r1.params  # extracted once
    from robotfb.robots import tree_family

    fresh = tree_family.params_of(r1)
    assert all(np.array_equal(a, b) for a, b in zip(r1.params, fresh, strict=True))
