"""Robots: the plant and the model the controller uses (kinematics and rigid-body dynamics)."""

from robotfb.robots.base import Robot, RobotBase

__all__ = ["Robot", "RobotBase"]
