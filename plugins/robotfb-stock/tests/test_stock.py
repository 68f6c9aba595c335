"""The stock robots: registered, conformant, and tracking their default trajectories."""

import numpy as np
import pytest
from robotfb_stock.locate import robots_dir

from robotfb import registry, simulate
from robotfb.robots.conformance import check_robot

STOCK = ["ur5", "panda", "z1", "so101", "xarm7", "double-pendulum"]


def test_urdfs_found_without_a_loader():
    d = robots_dir()
    assert d.parts[-4:] == ("cmeel.prefix", "share", "example-robot-data", "robots")


@pytest.mark.parametrize("name", STOCK)
def test_registered_by_this_package(name):
    info = {i.name: i for i in registry.robots.info()}
    assert info[name].package == "robotfb-stock" and info[name].error is None


@pytest.mark.parametrize("name", STOCK)
def test_conformance(name):
    robot = registry.robots.load(name)()
    rng = np.random.default_rng(1)
    for _ in range(2):
        q = robot.default_q0() + rng.uniform(-0.2, 0.2, robot.n)
        v = rng.uniform(-1, 1, robot.n)
        r = check_robot(robot, q, v)
        assert r["jacobian"] < 1e-6, r
        assert r["jacobian_dot"] < 1e-6 and r["property4"] < 1e-7 and r["forward_dynamics"] < 1e-9
        assert r["mass_min_eig"] > 0


def test_pose_error_is_the_log_map():
    robot = registry.robots.load("ur5")()
    x, _ = robot.kinematics(robot.default_q0())
    import pinocchio as pin

    np.testing.assert_allclose(x[3:], 0.0, atol=1e-12)  # orientation relative to R(q0)
    R = robot._placement(robot.default_q0()).rotation
    Rd = pin.exp3(np.array([0.0, 0.0, 0.01])) @ R  # rotate by 0.01 rad about world z
    xd = np.concatenate([x[:3] + np.array([0.001, 0, 0]), pin.log3(R.T @ Rd)])
    np.testing.assert_allclose(robot.task_error(xd, x), [0.001, 0, 0, 0, 0, 0.01], atol=1e-12)


@pytest.mark.parametrize(
    ("name", "m", "redundant"),
    [
        ("ur5", 6, False),
        ("panda", 6, True),
        ("z1", 6, False),
        ("so101", 3, True),
        ("xarm7", 6, True),
        ("double-pendulum", 2, False),
    ],
)
def test_task_modes(name, m, redundant):
    robot = registry.robots.load(name)()
    assert robot.m == m and robot.redundant is redundant
    assert ("redundant" in robot.describe()) is redundant


# final |e| after the default 20 s (measured values in the README), with margin
LIMITS = {
    "ur5": 1e-4,
    "panda": 1e-4,
    "z1": 1e-4,
    "so101": 1e-4,
    "xarm7": 2e-4,
    "double-pendulum": 1e-4,
}


@pytest.mark.parametrize("name", STOCK)
def test_tracks_its_default_trajectory(name):
    r = simulate({"robot": {"name": name}})
    assert r.completed, r.stop_cause
    assert r.t[-1] == pytest.approx(20.0)
    m = r.metrics()
    assert m["final_abs_e"] < LIMITS[name]
    assert m["rms_abs_e_tail"] < 3 * LIMITS[name]


def test_check_gains_runs_on_a_urdf_arm():
    from robotfb.config import load_config
    from robotfb.sim.build import build
    from robotfb.theorem.conditions import check_gains

    s = build(load_config(overrides={"robot": {"name": "ur5"}, "simulation": {"duration": 5.0}}))
    c = check_gains(s, samples=50, effort=0.02)
    # no certified enclosure for a URDF arm: sampled lower bounds only, so never a PASS
    assert c.method == "sampled" and c.verdict != "pass"
    for name in ("zeta_N1", "zeta_N2", "rho_o", "rho_c"):
        b = c.bounds[name]
        assert np.isfinite(b.lo) and b.lo > 0 and b.hi == np.inf, (name, b)
    assert c.region["valid_samples"] > 0


@pytest.mark.parametrize("name", STOCK)
def test_compiled_loop_equals_the_interpreted_loop(name):
    """The default engine runs a stock robot on the compiled driver; the reference engine runs
    the same driver interpreted, calling the same tree kernels one by one from Python (what it
    checks is the compiled composition, not the kernels: see the Pinocchio test below). They
    agree to 1e-9 of each series' scale (kalman observer: the implicit model-free one amplifies
    rounding inside its boundary layer, see tests/test_driver.py)."""
    cfg = {"robot": {"name": name}, "observer": {"name": "kalman"}, "simulation": {"duration": 1}}
    a = simulate(cfg)
    b = simulate({**cfg, "simulation": {"duration": 1, "engine": "reference"}})
    assert (
        a.settings["engine"] == "fast (compiled)"
        and b.settings["engine"] == "reference (Python loop)"
    )
    for k in ("q", "dq", "qh", "dqh", "x", "e", "tau"):
        x, y = getattr(a, k), getattr(b, k)
        assert np.abs(x - y).max() <= 1e-9 * max(1.0, float(np.abs(y).max())), k


@pytest.mark.parametrize("name", STOCK)
def test_compiled_plant_steps_equal_pinocchio(name):
    """Independent of the tree kernels: every recorded sample of a compiled run is the one
    before it advanced by the run's classical RK4 substeps over dt (torque held) of
    Pinocchio's ABA with the URDF joint damping Fd v, to 1e-10 of the state's scale."""
    import pinocchio as pin

    robot = registry.robots.load(name)()
    model = robot.model
    data = model.createData()
    Fd = np.asarray(robot.Fd, float)
    r = simulate({"robot": {"name": name}, "simulation": {"duration": 0.05}})
    assert r.completed and r.q.shape == (51, robot.n)
    sim = r.config["simulation"]
    assert sim["integrator"] == "rk4" and sim["record_every"] == 1
    sub = int(sim["substeps"])  # (a stiff arm's default is more than one)

    def f(q, v, tau):
        return pin.aba(model, data, q, v, tau - Fd @ v)

    def rk4(q, v, tau, h):
        k1 = f(q, v, tau)
        v2 = v + 0.5 * h * k1
        k2 = f(q + 0.5 * h * v, v2, tau)
        v3 = v + 0.5 * h * k2
        k3 = f(q + 0.5 * h * v2, v3, tau)
        v4 = v + h * k3
        k4 = f(q + h * v3, v4, tau)
        return q + h / 6 * (v + 2 * v2 + 2 * v3 + v4), v + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    worst_q = worst_v = 0.0
    for k in range(r.t.size - 1):
        qn, vn, tau = r.q[k], r.dq[k], r.tau[k]
        for _ in range(sub):
            qn, vn = rk4(qn, vn, tau, r.dt / sub)
        worst_q = max(worst_q, float(np.abs(qn - r.q[k + 1]).max()))
        worst_v = max(worst_v, float(np.abs(vn - r.dq[k + 1]).max()))
    assert worst_q <= 1e-10 * max(1.0, float(np.abs(r.q).max())), worst_q
    assert worst_v <= 1e-10 * max(1.0, float(np.abs(r.dq).max())), worst_v
    assert np.abs(r.dq).max() > 1e-3  # the arm moved: the check is not vacuous
