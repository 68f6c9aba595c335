"""The robot of a saved run as Pinocchio models with visual geometry, for the 3-D view.

- A URDF robot (``urdf``, the stock arms): the visual meshes of its URDF through Pinocchio
  (``buildGeomFromUrdf`` on the robot's own, possibly reduced, model; ``package://`` paths are
  looked up in the folders above the URDF, where example-robot-data keeps them). When a mesh
  is missing or unreadable: simple link geometry (:func:`simple_geometry`).
- ``planar2``: a two-link arm built from its link lengths ``l1``, ``l2``, its task plane drawn
  as the world's x-z plane (x1 horizontal, x2 up: gravity acts along -x2, as in (63)).
- Any other robot with a Pinocchio ``model``: simple link geometry; else no view.

:func:`task_to_world` maps task positions (xd, x) into the same world frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

#: radius of the simple links and joints of :func:`simple_geometry`, m (a fraction of the reach)
LINK_RADIUS_FRACTION = 0.025
#: colour of the simple geometry (RGBA)
LINK_COLOR = (0.55, 0.6, 0.7, 1.0)
JOINT_COLOR = (0.95, 0.55, 0.15, 1.0)


@dataclass
class Scene:
    """A robot to draw: Pinocchio ``model``, visual ``geometry`` model, the rows of the task
    vector that are world positions (``axes``: world axis per task row; ``fixed``: world
    coordinates of the axes the task does not hold) and how the geometry was made."""

    model: Any
    geometry: Any
    axes: list[int]
    fixed: np.ndarray
    source: str
    notes: list[str] = field(default_factory=list)


def _package_dirs(path: Path) -> list[str]:
    """Folders where ``package://`` mesh paths may resolve: every folder above the URDF."""
    return [str(p) for p in path.resolve().parents]


def simple_geometry(model: Any) -> Any:
    """A visual geometry model of cylinders from each joint to its child joints (and to the
    last frames) with a sphere at each joint, sized by the robot's reach."""
    import coal
    import pinocchio as pin

    geom = pin.GeometryModel()
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    pin.updateFramePlacements(model, data)
    pts = [data.oMi[j].translation for j in range(model.njoints)]
    pts += [f.translation for f in data.oMf]
    reach = max(float(np.ptp(np.array(pts), axis=0).max()), 0.1)
    r = LINK_RADIUS_FRACTION * reach
    segs: list[tuple[int, np.ndarray]] = []
    for j in range(1, model.njoints):
        segs.append((model.parents[j], model.jointPlacements[j].translation.copy()))
    has_child = {model.parents[j] for j in range(1, model.njoints)}
    for f in model.frames:  # the end-effector and tool frames beyond the last joints
        if f.parentJoint not in has_child and f.parentJoint > 0:
            segs.append((f.parentJoint, f.placement.translation.copy()))
    for k, (parent, d) in enumerate(segs):
        length = float(np.linalg.norm(d))
        if length < 1e-6:
            continue
        z = d / length  # coal's cylinder axis is its local z
        axis = np.cross([0.0, 0.0, 1.0], z)
        s, c = float(np.linalg.norm(axis)), float(z[2])
        rot = np.eye(3) if s < 1e-12 else pin.exp3(axis / s * np.arctan2(s, c))
        obj = pin.GeometryObject(f"link_{k}", parent, pin.SE3(rot, d / 2), coal.Cylinder(r, length))
        obj.meshColor = np.array(LINK_COLOR)
        geom.addGeometryObject(obj)
    for j in range(1, model.njoints):
        obj = pin.GeometryObject(f"joint_{j}", j, pin.SE3.Identity(), coal.Sphere(1.6 * r))
        obj.meshColor = np.array(JOINT_COLOR)
        geom.addGeometryObject(obj)
    return geom


def planar2_model(l1: float, l2: float) -> Any:
    """planar2 as a Pinocchio model: two revolute joints about world -y (so that q rotates x
    towards z: x = (l1 c1 + l2 c12, 0, l1 s1 + l2 s12)) and a tip frame at l2."""
    import pinocchio as pin

    model = pin.Model()
    axis = np.array([0.0, -1.0, 0.0])
    j1 = model.addJoint(0, pin.JointModelRevoluteUnaligned(axis), pin.SE3.Identity(), "joint1")
    j2 = model.addJoint(
        j1, pin.JointModelRevoluteUnaligned(axis), pin.SE3(np.eye(3), np.array([l1, 0, 0])),
        "joint2",
    )  # fmt: skip
    model.addFrame(
        pin.Frame("tip", j2, 0, pin.SE3(np.eye(3), np.array([l2, 0, 0])), pin.FrameType.OP_FRAME)
    )
    return model


def _urdf_visuals(robot: Any) -> tuple[Any, str, list[str]]:
    import pinocchio as pin

    path = Path(robot.path)
    text = robot.options.urdf_file[1] if robot.options.urdf_file else None
    dirs = _package_dirs(path)
    try:
        from robotfb.robots import validate

        with validate.capture_stderr():
            if text is not None:
                geom = pin.buildGeomFromUrdfString(
                    robot.model, text, pin.GeometryType.VISUAL, package_dirs=dirs
                )
            else:
                geom = pin.buildGeomFromUrdf(
                    robot.model, str(path), pin.GeometryType.VISUAL, package_dirs=dirs
                )
    except Exception as exc:  # a missing mesh file, a bad path: draw simple links instead
        why = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        return simple_geometry(robot.model), "simple links", [f"meshes not loaded: {why}"]
    missing = [
        g.meshPath
        for g in geom.geometryObjects
        if g.meshPath and not g.meshPath.startswith("BOX") and not Path(g.meshPath).is_file()
    ]
    meshes = [g for g in geom.geometryObjects if g.meshPath and Path(g.meshPath).is_file()]
    if missing or not geom.geometryObjects:
        note = f"{len(missing)} mesh files missing" if missing else "the URDF has no visuals"
        return simple_geometry(robot.model), "simple links", [note]
    _triangles_for_collada(geom)
    return geom, f"URDF visual meshes ({len(meshes)} files)", []


def _triangles_for_collada(geom: Any) -> None:
    """Collada (.dae) meshes as the triangles Pinocchio loaded (coal, through assimp): the
    Collada loader of Meshcat's viewer drops the parts of multi-part files (the UR5's forearm
    is lost), triangles draw every part. The loaded triangles are already scaled by the URDF's
    scale, so the object's scale becomes 1."""
    import coal

    for g in geom.geometryObjects:
        if g.meshPath.lower().endswith(".dae") and isinstance(g.geometry, coal.BVHModelBase):
            g.meshPath = g.meshPath + ".triangles"  # not a file type Meshcat loads itself
            g.meshScale = np.ones(3)


def robot_scene(res: Any) -> Scene:
    """The robot of ``res`` (its resolved configuration) to draw (module docstring).

    Raises
    ------
    ValueError
        When the run carries no configuration or its robot has no geometry to draw.
    """
    from robotfb.config import RobotSection
    from robotfb.sim.build import build_robot

    if not res.config or "robot" not in res.config:
        raise ValueError("the run has no configuration to rebuild its robot from")
    robot = build_robot(RobotSection.model_validate(res.config["robot"]))
    m = res.x.shape[1] if res.x.ndim == 2 else 0
    if robot.name == "planar2" and hasattr(robot, "l1"):
        model = planar2_model(float(robot.l1), float(robot.l2))
        return Scene(model, simple_geometry(model), [0, 2], np.zeros(3), "planar2 link lengths")
    model = getattr(robot, "model", None)
    if model is None or not hasattr(model, "njoints"):
        raise ValueError(f"robot {robot.name!r} has no kinematic model to draw")
    if hasattr(robot, "path"):
        geom, source, notes = _urdf_visuals(robot)
    else:
        geom, source, notes = simple_geometry(model), "simple links", []
    task = getattr(robot, "task", "position")
    if task == "planar":
        axes = ["xyz".index(a) for a in robot.task_labels]
    else:
        axes = [0, 1, 2][: min(3, m)]
    fixed = np.asarray(robot._placement(res.q[0]).translation if res.q.size else np.zeros(3))
    return Scene(model, geom, axes, np.array(fixed, float), source, notes)


def task_to_world(scene: Scene, x: np.ndarray) -> np.ndarray:
    """World positions (k, 3) of task positions ``x`` (k, m): the task's position rows on
    their world axes, the other world coordinates held at the initial end-effector's."""
    out = np.tile(scene.fixed, (x.shape[0], 1))
    for row, axis in enumerate(scene.axes):
        out[:, axis] = x[:, row]
    return out
