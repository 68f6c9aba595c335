"""Actuator dynamics (robotfb.sim.actuator): the lag's step response and the rate-limited ramp
in closed form; the driver applies them to the plant only when configured."""

from __future__ import annotations

import math

import numpy as np
import pytest

import robotfb
from robotfb.sim.actuator import actuate, actuator_params
from robotfb.sim.build import as_setup


def _response(A, command, ta0, steps):
    ta = np.array(ta0, float)
    out = []
    for _ in range(steps):
        actuate.py_func(A, command, ta)
        out.append(ta.copy())
    return np.array(out)


def test_first_order_lag_step_response():
    T, h = 0.02, 1e-3
    A = actuator_params(T, None, 2, h)
    out = _response(A, np.array([3.0, -1.0]), [0.0, 0.0], 50)
    k = np.arange(1, 51)[:, None]
    want = np.array([3.0, -1.0]) * (1 - np.exp(-k * h / T))  # closed form at t = k h
    assert np.allclose(out, want, rtol=1e-12, atol=1e-14)


def test_rate_limit_ramp_then_lag():
    h, R = 1e-3, 100.0
    A = actuator_params(0.0, np.array([R, 2 * R]), 2, h)
    out = _response(A, np.array([1.0, 1.0]), [0.0, 0.0], 20)
    k = np.arange(1, 21)
    # no lag: a ramp at R (joint 1: 10 steps to reach 1 N m) and then exactly the command
    assert np.allclose(out[:, 0], np.minimum(R * h * k, 1.0), atol=1e-12)
    assert np.allclose(out[:, 1], np.minimum(2 * R * h * k, 1.0), atol=1e-12)
    # with a lag, the rate is bounded everywhere and the lag's increments are met below it
    A = actuator_params(0.01, np.array([R, R]), 2, h)
    out = _response(A, np.array([5.0, 0.05]), [0.0, 0.0], 400)
    rate = np.diff(np.vstack([[0.0, 0.0], out]), axis=0) / h
    assert rate.max() <= R * (1 + 1e-12)
    assert out[0, 1] == pytest.approx(0.05 * (1 - math.exp(-0.1)))


def test_starts_at_the_first_command():
    A = actuator_params(0.5, None, 2, 1e-3)
    out = _response(A, np.array([2.0, 4.0]), [np.nan, np.nan], 3)
    assert out.tolist() == [[2.0, 4.0]] * 3


def test_driver_applies_the_actuator_to_the_plant_only_when_configured():
    base = {"simulation": {"duration": 0.3}}
    assert as_setup(base).blocks.actuator is None
    r0 = robotfb.simulate(base)
    # no lag and a rate limit that never binds: the same run to rounding
    loose = {**base, "plant": {"torque_rate_limit": 1e9}}
    s = as_setup(loose)
    assert s.blocks.actuator is not None and s.blocks.plant is s.blocks.model
    r1 = robotfb.simulate(loose)
    assert np.allclose(r1.q, r0.q, rtol=0, atol=1e-12)
    assert "actuator dynamics (not in the controller's model)" in r1.settings
    # a lag: the plant lags, the command (what the controller and observer see) reacts
    r2 = robotfb.simulate({**base, "plant": {"torque_time_constant": 0.005}})
    assert r2.completed and np.abs(r2.q - r0.q).max() > 1e-6
