"""Sensor and actuator models: quantization, noise, delay, seeds, torque saturation."""

import math

import numpy as np

from robotfb import simulate
from robotfb.sim.sensing import Sensor


def test_quantization_on_the_grid():
    s = Sensor(2, counts_per_rev=4096)
    q = np.array([0.4001, -1.23456])
    m = s.read(q)
    d = 2 * math.pi / 4096
    np.testing.assert_allclose(m / d, np.round(m / d), atol=1e-9)
    assert np.all(np.abs(m - q) <= d / 2 + 1e-15)


def test_noise_seeded_and_sized():
    a = Sensor(1, noise_std=1e-3, seed=4)
    b = Sensor(1, noise_std=1e-3, seed=4)
    xa = np.array([a.read(np.zeros(1))[0] for _ in range(20000)])
    xb = np.array([b.read(np.zeros(1))[0] for _ in range(20000)])
    np.testing.assert_array_equal(xa, xb)
    assert abs(xa.std() - 1e-3) < 3e-5 and abs(xa.mean()) < 3e-5


def test_delay_whole_samples():
    s = Sensor(1, delay=3)
    out = [s.read(np.array([float(k)]))[0] for k in range(8)]
    assert out == [0.0, 0.0, 0.0, 0.0, 1.0, 2.0, 3.0, 4.0]


def test_ideal_is_identity():
    s = Sensor(2)
    q = np.array([0.1, 0.2])
    assert s.ideal and s.read(q) is q


def test_same_seed_same_run_bit_for_bit():
    cfg = {
        "simulation": {"duration": 1.0},
        "sensing": {"counts_per_rev": 4096, "noise_std": 2e-4, "seed": 7},
    }
    a, b = simulate(cfg), simulate(cfg)
    for k in ("q", "dq", "qh", "dqh", "tau", "e"):
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k))
    cfg["sensing"]["seed"] = 8
    c = simulate(cfg)
    assert not np.array_equal(a.tau, c.tau)


def test_recorded_error_uses_the_true_position():
    r = simulate({"simulation": {"duration": 0.5}, "sensing": {"counts_per_rev": 256}})
    x_true = np.column_stack(
        [
            0.6 * np.cos(r.q[:, 0]) + 0.6 * np.cos(r.q.sum(1)),
            0.6 * np.sin(r.q[:, 0]) + 0.6 * np.sin(r.q.sum(1)),
        ]
    )
    np.testing.assert_allclose(r.x, x_true, atol=1e-12)
    np.testing.assert_allclose(r.e, r.xd - x_true, atol=1e-12)


def test_torque_saturation():
    r = simulate({"simulation": {"duration": 1.0}, "actuation": {"torque_limit": [30.0, 20.0]}})
    assert np.abs(r.tau[:, 0]).max() <= 30.0 and np.abs(r.tau[:, 1]).max() <= 20.0
    assert np.abs(r.tau[:, 0]).max() == 30.0  # the paper's start saturates (169 N m unsaturated)
