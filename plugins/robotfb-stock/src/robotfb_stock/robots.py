"""The stock robots: a URDF of example-robot-data plus defaults that converge.

Each class is a :class:`robotfb.robots.urdf.UrdfRobot` whose options default to a sensible
end-effector frame, task mode and non-singular initial configuration; ``run_defaults`` give the
trajectory (a circle or Lissajous figure through the initial end-effector position, orientation
held), the observer started at rest at the first reading, and the duration. Kc and the plant
substeps are robotfb's URDF defaults (10 rad/s x diag M(q0), substeps from the stiffest plant
pole: :mod:`robotfb.robots.defaults`), as for any URDF robot.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field

from robotfb.robots.urdf import UrdfOptions, UrdfRobot
from robotfb.validators import TwoAxes
from robotfb_stock.locate import urdf


def _defaults(trajectory: dict[str, Any], duration: float = 20.0) -> dict[str, Any]:
    """Run defaults: the trajectory, the observer started at rest and the duration. Kc
    (10 rad/s x diag M(q0) per joint) and the plant substeps come from robotfb's URDF defaults
    (:mod:`robotfb.robots.defaults`), as for any URDF robot."""
    return {
        "trajectory": trajectory,
        "initial": {"observer_init": "at-rest"},
        "simulation": {"duration": duration},
    }


class UR5Options(UrdfOptions):
    """UR5 (6 joints), pose task at tool0."""

    path: str = Field(default_factory=lambda: urdf("ur_description/urdf/ur5_robot.urdf"))
    frame: str | None = "tool0"
    task: Literal["auto", "planar", "position", "pose"] = "pose"
    q0: tuple[float, ...] | None = (0.0, -1.2, 1.5, -1.9, -1.5708, 0.0)
    name: str | None = "ur5"


class UR5(UrdfRobot):
    """Universal Robots UR5, 6-D pose task at tool0 (example-robot-data)."""

    description = "Universal Robots UR5, pose task (6x6 J) at tool0"
    Options = UR5Options
    run_defaults = _defaults({"name": "circle", "radius": 0.05, "period": 10.0, "plane": "xy"})


class PandaOptions(UrdfOptions):
    """Franka Panda (7 joints, fingers locked), pose task at panda_hand_tcp."""

    path: str = Field(default_factory=lambda: urdf("panda_description/urdf/panda.urdf"))
    frame: str | None = "panda_hand_tcp"
    task: Literal["auto", "planar", "position", "pose"] = "pose"
    q0: tuple[float, ...] | None = (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785)
    locked_joints: tuple[str, ...] = ("panda_finger_joint1", "panda_finger_joint2")
    name: str | None = "panda"


class Panda(UrdfRobot):
    """Franka Emika Panda, redundant (6x7 J, damped pseudo-inverse), fingers locked."""

    description = "Franka Panda, pose task, redundant 6x7 J (damped pseudo-inverse)"
    Options = PandaOptions
    run_defaults = _defaults({"name": "circle", "radius": 0.05, "period": 10.0, "plane": "xy"})


class Z1Options(UrdfOptions):
    """Unitree Z1 (6 joints, gripper locked), pose task at link06."""

    path: str = Field(default_factory=lambda: urdf("z1_description/urdf/z1.urdf"))
    frame: str | None = "link06"
    task: Literal["auto", "planar", "position", "pose"] = "pose"
    q0: tuple[float, ...] | None = (0.0, 1.2, -1.0, -0.4, 0.3, 0.2)
    locked_joints: tuple[str, ...] = ("jointGripper",)
    name: str | None = "z1"


class Z1(UrdfRobot):
    """Unitree Z1 arm, 6-D pose task at link06, gripper locked."""

    description = "Unitree Z1, pose task (6x6 J) at link06, gripper locked"
    Options = Z1Options
    run_defaults = _defaults({"name": "circle", "radius": 0.04, "period": 10.0, "plane": "xz"})


class SO101Options(UrdfOptions):
    """SO-101 (5 joints, gripper locked), 3-D position task at gripper_frame_link."""

    path: str = Field(default_factory=lambda: urdf("so_arm_description/urdf/so101.urdf"))
    frame: str | None = "gripper_frame_link"
    task: Literal["auto", "planar", "position", "pose"] = "position"
    q0: tuple[float, ...] | None = (0.0, -0.6, 0.6, 0.6, 0.0)
    locked_joints: tuple[str, ...] = ("gripper",)
    name: str | None = "so101"


class SO101(UrdfRobot):
    """SO-101 arm, 3-D position task, redundant (3x5 J), gripper locked."""

    description = "SO-101 arm, position task, redundant 3x5 J (damped pseudo-inverse)"
    Options = SO101Options
    run_defaults = _defaults({"name": "circle", "radius": 0.02, "period": 10.0, "plane": "xy"})


class XArm7Options(UrdfOptions):
    """UFactory xArm7 (7 joints), pose task at link_eef."""

    path: str = Field(default_factory=lambda: urdf("xarm_description/urdf/xarm7.urdf"))
    frame: str | None = "link_eef"
    task: Literal["auto", "planar", "position", "pose"] = "pose"
    q0: tuple[float, ...] | None = (0.0, -0.5, 0.0, 0.9, 0.0, 1.4, 0.0)
    name: str | None = "xarm7"


class XArm7(UrdfRobot):
    """UFactory xArm7, pose task, redundant (6x7 J).

    Its URDF damping (2 N m s/rad) on a 1.4e-4 kg m^2 wrist is a 1.4e4 rad/s plant pole: the
    plant is integrated with 8 RK4 substeps per 1 ms sample (chosen by robotfb's URDF defaults).
    """

    description = "UFactory xArm7, pose task, redundant 6x7 J (damped pseudo-inverse)"
    Options = XArm7Options
    run_defaults = _defaults({"name": "circle", "radius": 0.05, "period": 10.0, "plane": "xy"})


class DoublePendulumOptions(UrdfOptions):
    """Double pendulum (2 joints about x), planar task in y-z at the tip."""

    path: str = Field(
        default_factory=lambda: urdf("double_pendulum_description/urdf/double_pendulum_simple.urdf")
    )
    frame: str | None = "link3"
    task: Literal["auto", "planar", "position", "pose"] = "planar"
    axes: TwoAxes = "yz"
    q0: tuple[float, ...] | None = (-0.4, -1.57)
    name: str | None = "double-pendulum"


class DoublePendulum(UrdfRobot):
    """Double pendulum of example-robot-data, planar task at the tip."""

    description = "double pendulum, planar task (y-z) at the tip"
    Options = DoublePendulumOptions
    run_defaults = _defaults({"name": "circle", "radius": 0.03, "period": 10.0, "plane": "xy"})
