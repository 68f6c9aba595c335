"""Defaults for arbitrary arm URDFs (robotfb.robots.defaults): fingers, frame, q0, Kc, substeps,
and arms from other packages tracking with no configuration (loaded as plain ``urdf:PATH``)."""

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from robotfb import simulate
from robotfb.config import parse_config
from robotfb.errors import ConfigError
from robotfb.robots import defaults
from robotfb.robots.urdf import UrdfRobot
from robotfb.sim.build import build

robots_dir = pytest.importorskip("robotfb_stock.locate").robots_dir

HERE = Path(__file__).parent
IIWA = str(HERE / "data" / "iiwa7_nomesh.urdf")  # hand-written, meshes missing
PLANAR = str(HERE.parent / "examples" / "planar2.urdf")


def erd(rel: str) -> str:
    return str(robots_dir() / rel)


PANDA = "panda_description/urdf/panda.urdf"
UR10 = "ur_description/urdf/ur10_robot.urdf"
Z1 = "z1_description/urdf/z1.urdf"
XARM = "xarm_description/urdf/xarm7.urdf"


def model(rel: str):
    return pin.buildModelFromUrdf(erd(rel))


def test_fingers_are_found_and_arms_kept():
    assert defaults.finger_joints(model(PANDA)) == ["panda_finger_joint1", "panda_finger_joint2"]
    assert defaults.finger_joints(model(Z1)) == ["jointGripper"]
    assert defaults.finger_joints(model(UR10)) == []
    assert defaults.finger_joints(pin.buildModelFromUrdf(IIWA)) == []


@pytest.mark.parametrize(
    ("rel", "frame"),
    [(PANDA, "panda_hand_tcp"), (UR10, "tool0"), (XARM, "link_eef"), (Z1, "link06")],
)
def test_default_frame(rel, frame):
    m = model(rel)
    name, why = defaults.default_frame(m, defaults.finger_joints(m))
    assert name == frame and why
    assert "finger" not in name


def test_default_frame_fallback_is_the_last_arm_link_not_a_finger():
    m = model(Z1)  # no tool/tcp frame: the link of joint6, not the gripper's
    name, why = defaults.default_frame(m, ["jointGripper"])
    assert name == "link06" and "joint6" in why


def test_default_q0_is_inside_limits_well_conditioned_and_deterministic():
    r1 = UrdfRobot(path=erd(PANDA))
    r2 = UrdfRobot(path=erd(PANDA))
    q = r1.default_q0()
    np.testing.assert_array_equal(q, r2.default_q0())
    assert r1.n == 7 and r1.frame == "panda_hand_tcp"
    lo, hi = r1.model.lowerPositionLimit, r1.model.upperPositionLimit
    assert np.all(q > lo) and np.all(q < hi)
    # conditioning checked independently with a fresh Pinocchio model and numpy's SVD
    full = model(PANDA)
    red = pin.buildReducedModel(full, [8, 9], pin.neutral(full))
    d = red.createData()
    J = pin.computeFrameJacobian(
        red, d, q, red.getFrameId("panda_hand_tcp"), pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    )
    s = np.linalg.svd(J, compute_uv=False)
    assert s[0] / s[-1] < defaults.Q0_MAX_COND
    assert "neutral configuration rejected (outside the joint limits)" in r1.defaults["q0"]


def test_neutral_q0_kept_when_well_conditioned():
    r = UrdfRobot(path=erd(Z1))
    np.testing.assert_array_equal(r.default_q0(), np.zeros(6))
    assert r.defaults["q0"].startswith("neutral configuration")


def test_kc_is_ten_times_diag_m_and_config_keeps_user_values():
    s = build(parse_config({"robot": {"name": "urdf", "path": IIWA}}))
    M = pin.crba(s.blocks.plant.model, s.blocks.plant.model.createData(), s.initial.q0)
    np.testing.assert_allclose(
        s.blocks.gains.Kc, 10 * np.diag(M), rtol=5e-3
    )  # 3 significant digits
    assert "diag M(q0)" in s.defaults["Kc"]
    s2 = build(parse_config({"robot": {"name": "urdf", "path": IIWA}, "gains": {"Kc": 3.0}}))
    assert s2.blocks.gains.Kc.tolist() == [3.0] * 7 and "Kc" not in s2.defaults
    # planar2 keeps the paper's scalar
    assert build(parse_config({})).blocks.gains.Kc.tolist() == [10.0, 10.0]


def test_stiffness_closed_form():
    M = np.diag([2.0, 1e-4])
    st = defaults.stiffness(M, np.diag([1.0, 2.0]), np.array([20.0, 1e-3]), 1e-3)
    assert st.plant_pole == pytest.approx(2e4) and st.plant_joint == 1
    assert st.loop_pole == pytest.approx(10.0)
    assert st.substeps_needed == 10  # 2e4 * 1e-3 / 2
    msg = defaults.substeps_message(st, 1e-3, 1, ["a", "b"])
    assert "'b'" in msg and "substeps >= 10" in msg and "2e+04" in msg
    assert defaults.substeps_message(st, 1e-3, 10, ["a", "b"]) is None
    fast = defaults.stiffness(M, np.zeros((2, 2)), np.array([10.0, 10.0]), 1e-3)
    assert "'b'" in defaults.loop_message(fast, 1e-3, ["a", "b"])  # 10 / 1e-4 = 1e5 rad/s
    assert defaults.loop_message(st, 1e-3, ["a", "b"]) is None  # Kc/M = 10 rad/s


def test_xarm_wrist_pole_gets_substeps():
    s = build(parse_config({"robot": {"name": "urdf", "path": erd(XARM)}}))
    # URDF damping 2 N m s/rad on the light wrist: ~1.5e4 rad/s, 1 ms samples: 8 RK4 steps
    assert s.config.simulation.substeps == 8
    assert "joint7" in s.defaults["substeps"]


def test_scalar_kc_on_a_light_wrist_is_a_hint_not_a_verdict():
    s = build(parse_config({"robot": {"name": "urdf", "path": erd(XARM)}, "gains": {"Kc": 10.0}}))
    hint = s.defaults["if the run stops"]
    assert "joint7" in hint and "Kc/M" in hint and "warning" not in s.defaults


def test_too_few_substeps_warn_and_name_the_stop(tmp_path):
    from typer.testing import CliRunner

    from robotfb.cli import app

    r = CliRunner().invoke(
        app,
        ["simulate", "--robot", f"urdf:{erd(XARM)}", "--set", "simulation.substeps=1", "-q"],
    )
    assert r.exit_code == 1
    assert "warning: joint 'joint7': plant pole Fd/M = 1.47e+04 rad/s" in r.stderr
    assert "substeps >= 8" in r.stderr and "likely why" in r.stderr


def test_a_task_row_no_joint_moves_names_working_axes():
    # planar2.urdf's joints turn about y: the frame never moves along y
    with pytest.raises(ConfigError) as exc:
        build(parse_config({"robot": {"name": "urdf", "path": PLANAR, "axes": "xy"}}))
    msg = str(exc.value)
    assert "[robot -> axes]" in msg and "y" in msg and "'xz'" in msg


def test_missing_meshes_still_load():
    r = UrdfRobot(path=IIWA)
    assert r.n == 7 and r.frame == "link_ee" and r.task == "pose"


@pytest.mark.parametrize(
    "path",
    [IIWA, erd(PANDA), erd("talos_data/robots/talos_left_arm.urdf")],
    ids=["iiwa7-handwritten", "panda-9", "talos-arm-7"],  # talos: fixed joints with <mimic>
)
def test_arm_tracks_with_no_configuration(path):
    res = simulate({"robot": {"name": "urdf", "path": path}})
    assert res.completed and res.simulated_time == pytest.approx(20.0)
    assert np.linalg.norm(res.e[-1]) < 1e-3


def test_continuous_joints_become_revolute_with_the_same_dynamics():
    text = Path(erd("kinova_description/robots/kinova.urdf")).read_text()
    r = UrdfRobot(path=erd("kinova_description/robots/kinova.urdf"))
    assert r.n == 6 and "continuous joints" in r.defaults
    # against the continuous model of Pinocchio: q = angle <-> (cos, sin)
    full = pin.buildModelFromXML(text)
    d = full.createData()
    q = r.default_q0()
    qc = []
    for j, jm in enumerate(list(full.joints)[1:]):
        if jm.nq == 2:
            qc += [np.cos(q[j]), np.sin(q[j])]
        else:
            qc.append(q[j])
    M = pin.crba(full, d, np.array(qc))
    M = np.triu(M) + np.triu(M, 1).T
    np.testing.assert_allclose(r.mass(q), M, atol=1e-12)
    assert defaults.continuous_as_revolute("<robot/>") is None


def test_default_axes_that_do_not_fit_are_replaced_by_the_one_pair_that_does():
    # the double pendulum turns about x: the default planar axes "xz" have x, no joint moves it
    r = UrdfRobot(path=erd("double_pendulum_description/urdf/double_pendulum_simple.urdf"))
    assert r.task_labels == ("y", "z") and "'yz'" in r.defaults["axes"]
    assert r.frame == "link3"  # the tip link (fixed to the last joint), not link2
    res = simulate({"robot": {"name": "urdf", "path": r.options.path}})
    assert res.completed and np.linalg.norm(res.e[-1]) < 1e-3


def test_a_locked_joint_named_like_a_link_is_locked_under_another_name():
    # SO-100: a joint and a link are both called "gripper"; Pinocchio refuses to lock it
    r = UrdfRobot(path=erd("so_arm_description/urdf/so100.urdf"))
    assert r.n == 5 and r.locked_joints == ("gripper",)
    assert "'gripper' locked as 'gripper_joint'" in r.defaults["joint names"]
    assert r.frame == "gripper" and r.model.frames[r.fid].type == pin.FrameType.BODY
