"""Reaching motions (robotfb.trajectories.segments): the quintic time law against its closed
form properties and finite differences; waypoint sequences with dwell; the workspace check."""

from __future__ import annotations

import numpy as np
import pytest

import robotfb
from robotfb.context import BuildContext
from robotfb.errors import ConfigError
from robotfb.trajectories.segments import (
    ReachOptions,
    ReachTrajectory,
    WaypointsOptions,
    WaypointsTrajectory,
    time_law,
)

X0 = np.array([0.9, 0.6])


def _fd_check(traj, t, order=4, h=1e-5):
    """Each derivative k >= 1 against the central difference of derivative k - 1."""
    d = traj.derivatives(t, order)
    for k in range(1, order + 1):
        hi, lo = traj.derivatives(t + h, k - 1)[k - 1], traj.derivatives(t - h, k - 1)[k - 1]
        fd = (hi - lo) / (2 * h)
        scale = max(1.0, float(np.abs(d[k]).max()))
        assert np.allclose(d[k], fd, atol=2e-6 * scale), k


def test_time_law_closed_form():
    tau = np.linspace(0, 1, 11)
    s = time_law(tau, 0)
    assert s[0] == 0.0 and s[-1] == 1.0
    # symmetric about the midpoint: s(1 - tau) = 1 - s(tau)
    assert np.allclose(s[::-1], 1 - s)
    # minimum jerk peak velocity: s'(1/2) = 15/8; s'' vanishes at the midpoint
    assert time_law(np.array([0.5]), 1)[0] == pytest.approx(1.875)
    assert time_law(np.array([0.5]), 2)[0] == pytest.approx(0.0, abs=1e-12)
    # the integral of s' over [0, 1] is 1 (Simpson on a fine grid)
    g = np.linspace(0, 1, 2001)
    w = np.ones_like(g)
    w[1:-1:2], w[2:-1:2] = 4, 2
    assert (w * time_law(g, 1)).sum() * (g[1] - g[0]) / 3 == pytest.approx(1.0, abs=1e-12)
    # outside [0, 1]: held
    assert time_law(np.array([-1.0, 2.0]), 0).tolist() == [0.0, 1.0]
    assert time_law(np.array([-1.0, 2.0]), 3).tolist() == [0.0, 0.0]


def test_reach_rest_to_rest_and_finite_differences():
    tr = ReachTrajectory(ReachOptions(target=(-0.1, 0.05), duration=2.0, start=0.5),
                         BuildContext(x0=X0))  # fmt: skip
    x, v, a = tr.derivatives(np.array([0.0, 0.5, 2.5, 9.0]), 2)
    assert np.allclose(x[:, 0], X0) and np.allclose(x[:, 1], X0)
    assert np.allclose(x[:, 2], X0 + np.array([-0.1, 0.05])) and np.allclose(
        x[:, 3], X0 + np.array([-0.1, 0.05])
    )
    assert np.allclose(v, 0.0) and np.allclose(a, 0.0)
    # the peak speed of a minimum-jerk reach is 15/8 |d| / T at the midpoint
    v_mid = tr.derivatives(1.5, 1)[1]
    assert np.linalg.norm(v_mid) == pytest.approx(1.875 * np.hypot(0.1, 0.05) / 2.0)
    _fd_check(tr, np.linspace(0.6, 2.4, 13))


def test_reach_absolute_target_and_pose_task():
    tr = ReachTrajectory(ReachOptions(target=(0.7, 0.5), relative=False), BuildContext(x0=X0))
    assert np.allclose(tr.derivatives(5.0, 0)[0], [0.7, 0.5])
    x0 = np.arange(6.0) / 10
    pose = ReachTrajectory(ReachOptions(), BuildContext(x0=x0))
    xe = pose.derivatives(10.0, 0)[0]
    assert np.allclose(xe[:3], x0[:3] - 0.1) and np.array_equal(xe[3:], x0[3:])
    with pytest.raises(ValueError, match="target: has 2 values, the task needs 3"):
        ReachTrajectory(ReachOptions(target=(0.1, 0.1)), BuildContext(x0=np.zeros(3)))


def test_waypoints_dwell_and_derivatives():
    pts = ((-0.1, 0.0), (-0.1, -0.1), (0.0, 0.0))
    tr = WaypointsTrajectory(
        WaypointsOptions(points=pts, durations=(1.0, 2.0, 1.5), dwell=(0.5, 0.0, 1.0)),
        BuildContext(x0=X0),
    )
    assert tr.starts.tolist() == [0.0, 1.5, 3.5]
    assert tr.t_end == 5.0
    # dwell after the first segment: held at P1 with zero velocity
    x, v = tr.derivatives(np.array([1.0, 1.2, 1.5]), 1)
    assert np.allclose(x, (X0 + np.array([-0.1, 0.0]))[:, None]) and np.allclose(v, 0.0)
    # no dwell at P2: the motion still passes through it at rest
    x, v = tr.derivatives(3.5, 1)
    assert np.allclose(x, X0 + np.array([-0.1, -0.1])) and np.allclose(v, 0.0)
    _fd_check(tr, np.concatenate([np.linspace(0.05, 0.95, 7), np.linspace(1.6, 3.4, 7)]))


def test_waypoints_option_errors():
    ctx = BuildContext(x0=X0)
    with pytest.raises(ValueError, match="durations: has 2 values for 3 waypoints"):
        WaypointsTrajectory(WaypointsOptions(points=((0, 0),) * 3, durations=(1, 2)), ctx)
    with pytest.raises(ValueError, match="must be > 0"):
        WaypointsOptions(durations=0.0)
    with pytest.raises(ValueError, match="must be >= 0"):
        WaypointsOptions(dwell=(-1.0,))
    with pytest.raises(ValueError, match="same number of values"):
        WaypointsOptions(points=((0, 0), (0, 0, 0)))


def test_reach_run_tracks_and_outside_workspace_is_refused():
    cfg = {
        "trajectory": {"name": "reach", "target": [-0.1, -0.1], "duration": 1.0},
        "initial": {"observer_init": "at-rest"},
        "simulation": {"duration": 2.0},
    }
    r = robotfb.simulate(cfg)
    assert r.completed and np.array_equal(r.e[0], [0.0, 0.0])
    assert np.abs(r.e[-1]).max() < 1e-3  # at rest at the target a second after the motion
    assert np.allclose(r.xd[-1], r.xd[0] + [-0.1, -0.1])
    far = {**cfg, "trajectory": {"name": "reach", "target": [0.3, 0.3]}}
    with pytest.raises(ConfigError, match=r"\[trajectory\] reach: the path leaves the workspace"):
        robotfb.simulate(far)
