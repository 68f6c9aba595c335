"""Desired task-space trajectories x_d(t) with analytic time derivatives."""

from robotfb.trajectories.base import Trajectory

__all__ = ["Trajectory"]
