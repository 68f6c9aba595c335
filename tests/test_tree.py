"""The compiled rigid-body kernels (robotfb.robots.tree) against Pinocchio, finite differences
and the Christoffel form, and the compiled URDF loop against the interpreted loop (the
``reference`` engine: the same driver run by Python, calling the same tree kernels; it checks
the compiled composition, the kernels are checked against Pinocchio above).

The test robot is a synthetic URDF written here: a kinematic tree (a branch off link 2 that
does not carry the end-effector), joints about X, Z and unaligned axes, an unaligned prismatic
joint, off-diagonal link inertias, centres of mass off the joint axes, and a massive fixed
tool link that Pinocchio merges into its parent.
"""

import json
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from robotfb.robots import tree as T
from robotfb.robots import tree_family as TF
from robotfb.robots.planar2 import _rotate
from robotfb.robots.urdf import UrdfRobot, unsupported_model
from test_driver import assert_agree, both  # tests/ is on sys.path

PLANAR_OPTS = {  # examples/planar2.urdf as the paper's robot
    "path": str(Path(__file__).parent.parent / "examples" / "planar2.urdf"),
    "frame": "tool",
    "task": "planar",
    "axes": "xz",
    "gravity": (0.0, 0.0, -9.8),
    "q0": (0.4, 0.4),
}

_LINK = """  <link name="{name}">
    <inertial>
      <origin xyz="{c}" rpy="{rpy}"/>
      <mass value="{m}"/>
      <inertia ixx="{i[0]}" ixy="{i[3]}" ixz="{i[4]}" iyy="{i[1]}" iyz="{i[5]}" izz="{i[2]}"/>
    </inertial>
  </link>
"""
_JOINT = """  <joint name="{name}" type="{kind}">
    <parent link="{parent}"/>
    <child link="{child}"/>
    <origin xyz="{xyz}" rpy="{rpy}"/>
    <axis xyz="{axis}"/>
    <limit effort="{effort}" velocity="3" lower="-3" upper="3"/>
    <dynamics damping="{damping}"/>
  </joint>
"""
U = (1 / math.sqrt(14), 2 / math.sqrt(14), 3 / math.sqrt(14))  # an unaligned unit axis
P = (0.6, 0.8, 0.0)
# (joint, type, parent link, child link, origin xyz, origin rpy, axis, damping)
JOINTS = [
    ("j1", "revolute", "base", "l1", "0 0 0.1", "0 0 0", "0 0 1", 0.1),
    ("j2", "revolute", "l1", "l2", "0 0.05 0.3", "0.1 0.2 0.3", "1 0 0", 0.0),
    ("jb", "revolute", "l2", "lb", "0.1 0 0.1", "0 0.3 0", "0 1 0", 0.05),  # the branch
    ("j3", "prismatic", "l2", "l3", "0.02 0 0.35", "0 0 0", " ".join(map(str, P)), 0.2),
    ("j4", "revolute", "l3", "l4", "0 0 0.3", "-0.2 0 0.1", " ".join(map(str, U)), 0.0),
    ("j5", "revolute", "l4", "l5", "0.05 0 0.2", "0 0 0", "0 0 1", 0.0),
    ("j6", "revolute", "l5", "l6", "0 0 0.15", "0.3 -0.1 0", "1 0 0", 0.0),
    ("j7", "revolute", "l6", "l7", "0 0.03 0.1", "0 0 0", "0 1 0", 0.0),
]


def write_arm(path):
    rng = np.random.default_rng(11)
    links = ["base", "l1", "l2", "lb", "l3", "l4", "l5", "l6", "l7", "tool"]
    parts = ['<?xml version="1.0"?>\n<robot name="tree7">\n']
    for name in links:
        m = 0.3 + rng.uniform(0.2, 2.0)
        a = rng.uniform(0.0025, 0.01, 3)  # second moments of a mass distribution
        d = a.sum() - a  # principal moments that satisfy the triangle inequality
        off = rng.uniform(-0.001, 0.001, 3)
        c = " ".join(f"{x:.4f}" for x in rng.uniform(-0.05, 0.05, 3))
        rpy = " ".join(f"{x:.3f}" for x in rng.uniform(-0.5, 0.5, 3))
        parts.append(_LINK.format(name=name, c=c, rpy=rpy, m=f"{m:.3f}", i=(*d, *off)))
    for j, kind, parent, child, xyz, rpy, axis, damping in JOINTS:
        parts.append(_JOINT.format(name=j, kind=kind, parent=parent, child=child, xyz=xyz,
                                   rpy=rpy, axis=axis, effort=60, damping=damping))  # fmt: skip
    parts.append(
        '  <joint name="tool_joint" type="fixed">\n    <parent link="l7"/>\n'
        '    <child link="tool"/>\n    <origin xyz="0.02 0.01 0.08" rpy="0.2 0 0.4"/>\n'
        "  </joint>\n</robot>\n"
    )
    path.write_text("".join(parts))
    return path


Q0 = (0.2, 0.5, 0.1, 0.05, 0.4, -0.3, 0.6, 0.2)


@pytest.fixture(scope="module")
def arm_path(tmp_path_factory):
    return write_arm(tmp_path_factory.mktemp("tree") / "tree7.urdf")


def robots(arm_path):
    return {
        "pose": UrdfRobot(path=str(arm_path), frame="tool", task="pose", q0=Q0),
        "position": UrdfRobot(path=str(arm_path), frame="tool", task="position", q0=Q0),
        "planar2": UrdfRobot(**PLANAR_OPTS),
    }


@pytest.fixture(scope="module", params=["pose", "position", "planar2"])
def robot(request, arm_path):
    return robots(arm_path)[request.param]


def test_the_test_arm_has_what_it_should(arm_path):
    r = robots(arm_path)["pose"]
    kinds = [r.model.joints[i].shortname() for i in range(1, r.model.njoints)]
    assert "JointModelRevoluteUnaligned" in kinds and "JointModelPrismaticUnaligned" in kinds
    assert len(set(r.model.parents[1:])) < r.n  # a branch: some link has two children
    assert r.n == 8 and r.redundant
    assert unsupported_model(r) is None


class Kernels:
    """The kernels of one robot at one (q, v, w, tau), as arrays."""

    def __init__(self, robot, q, v, w, tau):
        tr = T.tree_of(robot)
        n = robot.n
        wk = TF.work_of(TF.params_of(robot))
        R, p, S, IC, CC, V, W, A, F = wk.R, wk.p, wk.S, wk.IC, wk.CC, wk.V, wk.Wv, wk.A, wk.F
        T.trig(q, wk.CSt)
        T.fk(tr.TI, tr.TF, q, R, p, S, wk.CSt)
        self.Re, self.pe = np.zeros((3, 3)), np.zeros(3)
        T.frame_pose(tr.TG, tr.TK, R, p, self.Re, self.pe)
        self.J6 = np.zeros((6, n))
        T.frame_jacobian(tr.TI, tr.TK, S, self.pe, self.J6)
        T.velocities(tr.TI, S, v, V)
        self.jdw = np.zeros(6)
        T.jdot_times(tr.TI, tr.TK, S, V, self.pe, w, self.jdw)
        T.inertias(tr.TF, R, p, IC)
        self.cw_g = np.zeros(n)
        T.bilinear_rnea(tr.TI, tr.TG, S, IC, v, w, True, self.cw_g, V, W, A, F)
        self.cw = np.zeros(n)
        T.bilinear_rnea(tr.TI, tr.TG, S, IC, v, w, False, self.cw, V, W, A, F)
        T.composite(tr.TI, IC, CC)
        self.M = np.zeros((n, n))
        T.crba(tr.TI, tr.TF, S, CC, self.M)
        self.qdd = np.zeros(n)
        T.forward_dynamics(tr.TI, tr.TF, tr.TG, q, v, tau, self.qdd, R, p, S, IC, CC, V, A, F,
                           np.zeros((n, n)), np.zeros(n), np.zeros((n, 2)))  # fmt: skip


def samples(robot, k=6, seed=4):
    rng = np.random.default_rng(seed)
    n = robot.n
    out = []
    for _ in range(k):
        q = robot.default_q0() + rng.uniform(-1, 1, n)
        out.append((q, rng.uniform(-2, 2, n), rng.uniform(-2, 2, n), rng.uniform(-5, 5, n)))
    return out


def close(a, b, rel=1e-11):
    scale = max(1.0, float(np.abs(b).max()))
    assert np.abs(np.asarray(a) - np.asarray(b)).max() <= rel * scale


def test_kernels_equal_pinocchio(robot):
    m, d, fid = robot.model, robot.data, robot.fid
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for q, v, w, tau in samples(robot):
        k = Kernels(robot, q, v, w, tau)
        J6 = pin.computeFrameJacobian(m, d, q, fid, lwa)
        close(k.Re, d.oMf[fid].rotation)
        close(k.pe, d.oMf[fid].translation)
        close(k.J6, J6)
        pin.computeJointJacobiansTimeVariation(m, d, q, v)
        pin.updateFramePlacements(m, d)
        close(k.jdw, pin.getFrameJacobianTimeVariation(m, d, fid, lwa) @ w)
        close(k.M, robot.mass(q))
        close(k.cw_g, robot.coriolis(q, v) @ w + robot.gravity(q))
        close(k.cw, robot.coriolis(q, v) @ w)
        # forward dynamics against ABA, relative to the acceleration's own scale
        close(k.qdd, robot.forward_dynamics(q, v, tau), rel=1e-9)


def test_jdot_is_the_time_derivative_of_j(robot):
    """Independent of Pinocchio: a central difference of the kernel's J along v."""
    h = 1e-6
    for q, v, w, tau in samples(robot, 3):
        jp = Kernels(robot, q + h * v, v, w, tau).J6
        jm = Kernels(robot, q - h * v, v, w, tau).J6
        np.testing.assert_allclose(Kernels(robot, q, v, w, tau).jdw, (jp - jm) / (2 * h) @ w,
                                   atol=1e-7)  # fmt: skip


def test_bilinear_pass_is_the_christoffel_coriolis_matrix(robot):
    """``Vm(q, v) w`` from the Christoffel symbols of finite differences of the kernel's M:
    ``[dM(v) w + dM(w) v - (v^T dM/dq_i w)_i] / 2``."""
    h = 1e-6
    n = robot.n
    for q, v, w, tau in samples(robot, 3):
        dM = []
        for i in range(n):
            e = np.zeros(n)
            e[i] = h
            dM.append((Kernels(robot, q + e, v, w, tau).M - Kernels(robot, q - e, v, w, tau).M)
                      / (2 * h))  # fmt: skip
        Mv = sum(dM[i] * v[i] for i in range(n))
        Mw = sum(dM[i] * w[i] for i in range(n))
        third = np.array([v @ dM[i] @ w for i in range(n)])
        np.testing.assert_allclose(Kernels(robot, q, v, w, tau).cw, 0.5 * (Mv @ w + Mw @ v - third),
                                   atol=1e-7)  # fmt: skip
        # and Vm(q, v) v + G(q) + M q'' = tau - Fd v: the forward dynamics inverts it
        k = Kernels(robot, q, v, v, tau)
        close(k.M @ k.qdd + k.cw_g + np.diag(robot.Fd) * v, tau, rel=1e-10)


@pytest.mark.parametrize("angle", [0.0, 1e-9, 1e-4, 0.5, 2.0, 3.13, math.pi - 1e-6, math.pi])
def test_log3_exp3(angle):
    rng = np.random.default_rng(1)
    for _ in range(5):
        axis = rng.normal(size=3)
        r = angle * axis / np.linalg.norm(axis)
        R = np.zeros((3, 3))
        TF.exp3(r, R)
        np.testing.assert_allclose(R, pin.exp3(r), atol=1e-15)
        out = np.zeros(3)
        TF.log3(pin.exp3(r), out)
        if angle == math.pi:  # both signs are the log
            assert min(np.abs(out - r).max(), np.abs(out + r).max()) < 1e-12
        else:
            np.testing.assert_allclose(out, r, atol=1e-12)
        if angle < 3.1:  # Pinocchio's log3 is exact here (it loses digits near pi)
            np.testing.assert_allclose(out, pin.log3(pin.exp3(r)), atol=1e-14)


def test_python_task_error_and_solve_equal_pinocchio_and_numpy(robot):
    """UrdfRobot.task_error and task_solve (the tree kernels of the compiled loop) against
    Pinocchio's SO(3) maps and numpy's (damped pseudo-)inverse."""
    rng = np.random.default_rng(5)
    m = robot.m
    for q, *_ in samples(robot, 5):
        x, J = robot.kinematics(q)
        xd = x + rng.normal(scale=0.4, size=m)
        ref = xd - x
        if robot.task == "pose":
            R0 = robot._Rref
            ref[3:] = pin.log3(R0 @ pin.exp3(xd[3:]) @ pin.exp3(x[3:]).T @ R0.T)
        np.testing.assert_allclose(robot.task_error(xd, x), ref, atol=1e-13)
        b = rng.normal(size=m)
        if robot.redundant:
            ref = J.T @ np.linalg.solve(J @ J.T + robot.options.damping**2 * np.eye(m), b)
        else:
            ref = np.linalg.solve(J, b)
        np.testing.assert_allclose(robot.task_solve(J, b), ref, rtol=1e-9, atol=1e-12)
    with pytest.raises(np.linalg.LinAlgError):
        UrdfRobot(**PLANAR_OPTS).task_solve(np.zeros((2, 2)), np.ones(2))


def test_unsupported_models_are_named():
    from robotfb.robots.planar2 import Planar2

    class Custom(UrdfRobot):
        def mass(self, q):
            return super().mass(q)

    assert "is not a URDF robot" in unsupported_model(Planar2())
    assert unsupported_model(Custom(**PLANAR_OPTS)) == "Custom overrides mass"


# ----------------------------------------------------------------------------------------------
# the compiled URDF loop against the interpreted loop (engine = "reference")

NOISY = {"counts_per_rev": 8192, "noise_std": 1e-4, "delay": 1, "seed": 2}
CASES = [
    {"observer": {"name": "kalman"}},
    {"observer": {"name": "exact"}, "sensing": NOISY, "actuation": {"torque_limit": 15.0}},
    {"observer": {"name": "high-gain", "model_based": True}},
    {"observer": {"name": "levant"}},
    {"observer": {"name": "kalman"}, "model": {"mass_scale": 1.2}},
    {"observer": {"name": "dirty-derivative"}, "robot": {"task": "position"}},
    {
        "observer": {"name": "model-free", "discretization": "euler"},
        "simulation": {"integrator": "euler", "substeps": 2, "record_every": 3},
    },
]
KC = [16.4, 63.0, 68.7, 3.3, 0.515, 0.902, 0.249, 0.092]  # 10 rad/s diag M(q0), as the stock arms


def arm_config(arm_path, case):
    cfg = json.loads(json.dumps(case))
    robot = {"name": "urdf", "path": str(arm_path), "frame": "tool", "task": "pose", "q0": Q0}
    cfg["robot"] = {**robot, **cfg.get("robot", {})}
    cfg.setdefault("gains", {"Kc": KC})
    cfg.setdefault("trajectory", {"name": "circle", "radius": 0.05, "period": 2.0})
    return cfg


@pytest.mark.parametrize("case", CASES, ids=lambda c: json.dumps(c)[:60])
def test_fast_urdf_loop_equals_the_interpreted_loop(arm_path, case):
    a, b = both(arm_config(arm_path, case), 0.3)
    assert a.completed and b.completed
    assert_agree(a, b)


def test_fast_urdf_loop_stops_like_the_interpreted_loop(arm_path):
    # a gain the 1 kHz loop cannot follow: both stop at the same sample for the same reason
    cfg = arm_config(arm_path, {"observer": {"name": "kalman"}, "gains": {"Kc": 3000.0}})
    a, b = both(cfg, 2.0)
    assert not a.completed and not b.completed
    assert a.stop_time == pytest.approx(b.stop_time)
    assert a.stop_cause.split(":")[0] == b.stop_cause.split(":")[0]
    # a reach beyond the workspace: the Jacobian turns singular
    far = {
        "observer": {"name": "kalman"},
        "trajectory": {"name": "circle", "radius": 1.0},
        "stop": {"max_condition": 100},
    }
    a, b = both(arm_config(arm_path, far), 3.0)
    assert not a.completed and a.stop_cause.startswith("Jacobian near singular")
    assert a.stop_time == pytest.approx(b.stop_time)
    assert a.stop_cause == b.stop_cause


def test_velocity_product_pass_equals_pinocchio_and_the_bilinear_pass(robot):
    """``rnea`` (the forward dynamics' pass): Pinocchio's nonLinearEffects to 1e-12 and the
    polarised pass at w = v to rounding."""
    tr = T.tree_of(robot)
    wk = TF.work_of(TF.params_of(robot))
    for q, v, _, _ in samples(robot):
        T.trig(q, wk.CSt)
        T.fk(tr.TI, tr.TF, q, wk.R, wk.p, wk.S, wk.CSt)
        T.inertias(tr.TF, wk.R, wk.p, wk.IC)
        fast, slow = np.zeros(robot.n), np.zeros(robot.n)
        T.rnea(tr.TI, tr.TG, wk.S, wk.IC, v, True, fast, wk.V, wk.A, wk.F)
        T.bilinear_rnea(tr.TI, tr.TG, wk.S, wk.IC, v, v, True, slow, wk.V, wk.Wv, wk.A, wk.F)
        close(fast, pin.nonLinearEffects(robot.model, robot.data, q, v), rel=1e-12)
        close(fast, slow, rel=1e-14)


def test_accel_memo_reuses_only_what_is_valid(robot):
    """The family's accel after prepare + mass at the same q (the memo hit of an exact
    reading) equals a fresh forward dynamics bit for bit; a different q, or the same scratch
    under other parameters (a mismatched model), recomputes; a stage from the base q takes its
    trigonometry by angle addition, equal to libm's to rounding."""
    P = TF.params_of(robot)
    n = robot.n
    zero = np.zeros(n)
    for q, v, _, tau in samples(robot, 3):
        fresh = np.zeros(n)
        TF.accel(P, TF.work_of(P), q, zero, v, tau, fresh)
        W = TF.work_of(P)
        TF.prepare(P, W, q)
        TF.mass(P, W, np.zeros((n, n)))
        hit = np.zeros(n)
        assert TF.accel(P, W, q, zero, v, tau, hit) and W.kc[2] == 0
        assert np.array_equal(hit, fresh)
        dq = np.full(n, 1e-3)
        moved, rotated = np.zeros(n), np.zeros(n)
        TF.accel(P, W, q, dq, v, tau, moved)  # libm at q + dq
        close(moved, robot.forward_dynamics(q + dq, v, tau), rel=1e-9)
        W3 = TF.work_of(P)  # a stage of a step from q: cos, sin by angle addition
        TF.base(P, W3, q)
        TF.accel(P, W3, q, dq, v, tau, rotated)
        want = [_rotate.py_func(q[i], math.cos(q[i]), math.sin(q[i]), dq[i]) for i in range(n)]
        assert np.array_equal(W3.CSt, np.array(want))  # the angle-addition path ran
        close(W3.CSt, np.stack([np.cos(q + dq), np.sin(q + dq)], axis=1), rel=1e-15)
        close(rotated, moved, rel=1e-13)
        # other parameters (heavier links) on the same scratch, at the same q
        P2 = P._replace(TF=P.TF.copy())
        P2.TF[:, 15] *= 2.0
        TF.prepare(P, W, q)
        TF.mass(P, W, np.zeros((n, n)))
        other, ref = np.zeros(n), np.zeros(n)
        TF.accel(P2, W, q, zero, v, tau, other)
        TF.accel(P2, TF.work_of(P2), q, zero, v, tau, ref)
        assert np.array_equal(other, ref) and not np.allclose(other, hit)
