"""The robot of a run for the 3-D view: planar2 from its link lengths (checked against its
closed-form kinematics), a stock arm from its URDF's visual meshes, simple links otherwise."""

import numpy as np
import pinocchio as pin
import pytest

from robotfb import simulate
from robotfb.view.scene import planar2_model, robot_scene, simple_geometry, task_to_world


def test_planar2_model_matches_the_closed_form():
    l1, l2 = 0.6, 0.45
    model = planar2_model(l1, l2)
    data = model.createData()
    tip = model.getFrameId("tip")
    for q in ([0.4, 0.4], [-1.0, 2.0], [3.0, -0.5]):
        pin.framesForwardKinematics(model, data, np.array(q))
        x1 = l1 * np.cos(q[0]) + l2 * np.cos(q[0] + q[1])  # (1) of the paper
        x2 = l1 * np.sin(q[0]) + l2 * np.sin(q[0] + q[1])
        assert np.allclose(data.oMf[tip].translation, [x1, 0.0, x2], atol=1e-12)


def test_simple_geometry_has_a_link_per_segment_and_a_sphere_per_joint():
    geom = simple_geometry(planar2_model(0.6, 0.6))
    names = [g.name for g in geom.geometryObjects]
    assert sum(n.startswith("link_") for n in names) == 2  # joint1 -> joint2 -> tip
    assert sum(n.startswith("joint_") for n in names) == 2


def test_scene_of_a_planar2_run_maps_the_task_plane_to_x_z():
    res = simulate({"simulation": {"duration": 0.05}})
    scene = robot_scene(res)
    assert scene.source == "planar2 link lengths"
    w = task_to_world(scene, res.x[:3])
    assert np.allclose(w[:, [0, 2]], res.x[:3]) and np.allclose(w[:, 1], 0)


def test_stock_arm_is_drawn_from_its_visual_meshes():
    res = simulate({"robot": {"name": "ur5"}, "simulation": {"duration": 0.02}})
    scene = robot_scene(res)
    assert scene.source == "URDF visual meshes (7 files)" and scene.notes == []
    objs = scene.geometry.geometryObjects
    # Collada meshes go as Pinocchio's loaded triangles, their scale already applied
    assert all(g.meshPath.endswith(".dae.triangles") for g in objs)
    assert all(np.allclose(g.meshScale, 1) for g in objs)


def test_a_urdf_without_meshes_gets_simple_links():
    res = simulate(
        {
            "robot": {"name": "urdf", "path": "tests/data/iiwa7_nomesh.urdf"},
            "simulation": {"duration": 0.02},
        }
    )
    scene = robot_scene(res)
    assert scene.source == "simple links"
    assert len(scene.geometry.geometryObjects) >= scene.model.njoints - 1


def test_a_run_without_configuration_is_refused():
    res = simulate({"simulation": {"duration": 0.02}})
    res.config = None
    with pytest.raises(ValueError, match="no configuration"):
        robot_scene(res)
