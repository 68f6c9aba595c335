"""URDF robots through Pinocchio: examples/planar2.urdf reproduces the analytic planar2 exactly;
input errors; model mismatch as configuration."""

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from robotfb import simulate
from robotfb.cli import app
from robotfb.robots.conformance import check_robot
from robotfb.robots.planar2 import Planar2
from robotfb.robots.urdf import UrdfRobot

EXAMPLES = Path(__file__).parent.parent / "examples"
URDF = str(EXAMPLES / "planar2.urdf")
OPTS = {
    "path": URDF,
    "frame": "tool",
    "task": "planar",
    "axes": "xz",
    "gravity": (0.0, 0.0, -9.8),
    "q0": (0.4, 0.4),
}
runner = CliRunner()


@pytest.fixture(scope="module")
def pair():
    return UrdfRobot(**OPTS), Planar2()


def states(k=25, seed=2):
    rng = np.random.default_rng(seed)
    return [(rng.uniform(-3, 3, 2), rng.uniform(-2, 2, 2), rng.uniform(-5, 5, 2)) for _ in range(k)]


@pytest.mark.parametrize(("q", "v", "tau"), states())
def test_pinocchio_equals_analytic_planar2(pair, q, v, tau):
    u, p = pair
    for a, b in [
        (u.mass(q), p.mass(q)),
        (u.coriolis(q, v) @ v, p.coriolis(q, v) @ v),
        (u.coriolis(q, v), p.coriolis(q, v)),
        (u.gravity(q), p.gravity(q)),
        (u.kinematics(q)[0], p.kinematics(q)[0]),
        (u.kinematics(q)[1], p.kinematics(q)[1]),
        (u.jacobian_dot(q, v), p.jacobian_dot(q, v)),
        (u.Fd, p.Fd),
        (u.forward_dynamics(q, v, tau), p.forward_dynamics(q, v, tau)),
    ]:
        np.testing.assert_allclose(a, b, atol=1e-10, rtol=0)


def test_urdf_conformance(pair):
    r = check_robot(pair[0], np.array([0.3, 1.1]), np.array([0.5, -0.7]))
    assert r["jacobian"] < 1e-8 and r["jacobian_dot"] < 1e-7 and r["property4"] < 1e-8
    assert r["forward_dynamics"] < 1e-10 and r["mass_min_eig"] > 0


def test_simulate_on_urdf_matches_planar2():
    T = 10.0
    a = simulate({"simulation": {"duration": T}})
    b = simulate(
        {
            "robot": {"name": "urdf", **OPTS, "gravity": [0.0, 0.0, -9.8]},
            "trajectory": {"name": "paper"},
            "initial": {"observer_init": "given"},
            "gains": {"Kc": 10.0},
            "simulation": {"duration": T},
        }
    )
    assert b.settings["robot"] == "planar2"  # the URDF's file name
    # The models agree to 1e-14, and the runs to 1e-10 until qt enters the Sgn boundary layer
    # (t ~ 0.5 s); after it a 1e-14 difference can move the entry by a sample (measured effect
    # 1.4e-5 m, far below the 1e-3 m of halving dt; see test_simulate.test_substeps_change_little)
    early = a.t < 0.4
    np.testing.assert_allclose(b.e[early], a.e[early], atol=1e-10)
    np.testing.assert_allclose(b.tau[early], a.tau[early], atol=1e-7)
    np.testing.assert_allclose(b.e, a.e, atol=1e-4)
    assert np.linalg.norm(b.e[-1]) < 1e-4 and np.linalg.norm(a.e[-1]) < 1e-4


def test_example_config_is_the_paper_on_the_urdf():
    from robotfb.config import load_config
    from robotfb.sim.build import build

    s = build(load_config(EXAMPLES / "planar2_urdf.toml"))
    assert s.blocks.trajectory.name == "paper" and s.initial.qh0.tolist() == [0.0, 0.0]
    assert s.blocks.plant.task == "planar" and s.blocks.plant.frame == "tool"


def test_effort_zero_means_no_limit(pair):
    assert np.all(np.isinf(pair[0].effort_limit))
    r = simulate(
        {
            "robot": {"name": "urdf", **OPTS},
            "trajectory": {"name": "paper"},
            "actuation": {"torque_limit": "urdf"},
            "simulation": {"duration": 0.2},
        }
    )
    assert r.settings["torque limit [N m]"] == "none"
    assert np.abs(r.tau).max() > 10  # nothing clipped


def test_model_mismatch_is_configuration():
    from robotfb.config import load_config
    from robotfb.sim.build import build

    base = {
        "robot": {"name": "urdf", **OPTS},
        "trajectory": {"name": "paper"},
        "simulation": {"duration": 10.0},
    }
    s = build(load_config(overrides={**base, "model": {"mass_scale": 1.2}}))
    assert s.blocks.model is not s.blocks.plant
    q = np.array([0.3, 0.9])
    np.testing.assert_allclose(s.blocks.model.mass(q), 1.2 * s.blocks.plant.mass(q), rtol=1e-12)
    np.testing.assert_allclose(
        s.blocks.model.gravity(q), 1.2 * s.blocks.plant.gravity(q), rtol=1e-12
    )
    matched = simulate(base)
    wrong = simulate({**base, "model": {"mass_scale": 1.2}})
    assert wrong.completed
    assert not np.allclose(wrong.e, matched.e)
    # planar2 too: a model section with other parameters
    s2 = build(load_config(overrides={"model": {"p4": 25.0}}))
    assert s2.blocks.model.gravity(q)[0] != s2.blocks.plant.gravity(q)[0]


def test_payload_adds_mass_at_the_frame():
    u0 = UrdfRobot(**OPTS)
    u1 = UrdfRobot(**OPTS, payload=0.5)
    q = np.array([0.2, 0.7])
    # a point mass m at the tip adds m g x_tip-height gradient: G changes by m g J_z^T
    _, J = u0.kinematics(q)
    np.testing.assert_allclose(u1.gravity(q) - u0.gravity(q), 0.5 * 9.8 * J[1], atol=1e-10)


def invoke(*args):
    return runner.invoke(app, list(args))


def test_cli_robot_urdf_path(tmp_path):
    cfg = _cfg(tmp_path, "[initial]\nq0 = [0.4, 0.4]\n")
    r = invoke(
        "simulate", "--robot", f"urdf:{URDF}", "--config", str(cfg), "--duration", "0.5", "--json"
    )
    assert r.exit_code == 0, r.output
    import json

    s = json.loads(r.stdout)["settings"]
    assert s["robot"] == "planar2" and s["trajectory"] == "circle"  # the URDF run defaults


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ["--robot", "urdf:/nonexistent/arm.urdf"],
            "error: --robot: no such URDF file: /nonexistent/arm.urdf",
        ),
        (["--robot", f"urdf:{EXAMPLES / 'paper.toml'}"], "error: --robot: "),
        (["--robot", "urdf:"], "error: --robot urdf: needs a file path after the colon"),
        (
            ["--robot", "planar2:arm.urdf"],
            "--robot planar2:arm.urdf: robot 'planar2' takes no file",
        ),
        (
            ["--robot", "urdf:/nonexistent/arm.urdf", "--set", "robot.path=/x.urdf"],
            "error: --set robot.path=/x.urdf: [robot -> path] no such URDF file: /x.urdf",
        ),
    ],
)
def test_cli_bad_urdf(args, message):
    r = invoke("simulate", *args)
    assert r.exit_code == 2
    assert message in r.stderr
    assert "Traceback" not in r.output and len(r.stderr.strip().splitlines()) == 1


def test_malformed_urdf(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot>")
    r = invoke("simulate", "--robot", f"urdf:{bad}")
    assert r.exit_code == 2
    assert f"--robot: {bad} is not a valid URDF" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def _cfg(tmp_path, text):
    p = tmp_path / "cfg.toml"
    p.write_text(text)
    return p


def test_unknown_frame_lists_frames(tmp_path):
    cfg = _cfg(tmp_path, f'[robot]\nname = "urdf"\npath = "{URDF}"\nframe = "hand"\n')
    r = invoke("simulate", "--config", str(cfg))
    assert r.exit_code == 2
    assert "[robot -> frame] no frame 'hand' in planar2.urdf (frames: universe, " in r.stderr
    assert "tool" in r.stderr


def test_singular_q0(tmp_path):
    cfg = _cfg(
        tmp_path,
        f'[robot]\nname = "urdf"\npath = "{URDF}"\nframe = "tool"\n'
        'q0 = [0.3, 0.0]\n[trajectory]\nname = "paper"\n',
    )
    r = invoke("simulate", "--config", str(cfg))
    assert r.exit_code == 2
    assert "[robot -> q0] [0.3, 0.0] is singular: cond(J) =" in r.stderr


def test_fewer_joints_than_task_coordinates(tmp_path):
    cfg = _cfg(tmp_path, f'[robot]\nname = "urdf"\npath = "{URDF}"\ntask = "position"\n')
    r = invoke("simulate", "--config", str(cfg))
    assert r.exit_code == 2
    assert "[robot -> task] planar2.urdf has 2 joints, fewer than the 3 coordinates" in r.stderr
