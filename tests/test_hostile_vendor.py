"""Vendor URDFs and honest estimates (issue 25, item 7). A link whose principal moments violate
the triangle inequality by 0.8% (the xArm6 case: 0.0269 > 0.003058 + 0.02364) is refused with
a message saying by how much and naming ``[robot] balance_inertia``; with it the moments become
their mean, MuJoCo's balanceinertia rule, checked against a URDF written with ``mean * I`` by
hand (and against MuJoCo itself when it is installed). The up-front time estimate uses the
measured per-step costs of benchmarks/step_cost.json."""

from __future__ import annotations

import json
import string
import tomllib
from pathlib import Path

import numpy as np
import pytest

from hostile_support import run
from robotfb.errors import ConfigError

HERE = Path(__file__).parent
CORPUS = tomllib.loads((HERE / "hostile" / "cases.toml").read_text(encoding="utf-8"))
TEMPLATE = string.Template((HERE / "hostile" / "arm.urdf.tmpl").read_text(encoding="utf-8"))
XARM = (0.003058, 0.02364, 0.0269)  # principal moments of the xArm6 link, kg m^2
MEAN = sum(XARM) / 3


def _urdf(path: Path, tensor: np.ndarray) -> Path:
    keys = ("i2xx", "i2xy", "i2xz", "i2yy", "i2yz", "i2zz")
    idx = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))
    vals = {k: repr(float(tensor[i])) for k, i in zip(keys, idx, strict=True)}
    path.write_text(TEMPLATE.substitute({**CORPUS["urdf_defaults"], **vals}), encoding="utf-8")
    return path


def _config(d: Path, urdf: Path, extra: str = "") -> Path:
    cfg = d / "arm.toml"
    cfg.write_text(
        f'[robot]\nname = "urdf"\npath = "{urdf}"\nframe = "tool"\ntask = "planar"\naxes = "xz"\n'
        f'gravity = [0.0, 0.0, -9.8]\nq0 = [0.4, 0.4]\n{extra}\n[trajectory]\nname = "paper"\n'
        '[initial]\nobserver_init = "given"\n[simulation]\nduration = 0.05\n'
    )
    return cfg


def _rotated(moments) -> np.ndarray:
    a, b = 0.4, -0.7
    Rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    Rx = np.array([[1, 0, 0], [0, np.cos(b), -np.sin(b)], [0, np.sin(b), np.cos(b)]])
    R = Rz @ Rx
    return R @ np.diag(moments) @ R.T


def _robot(urdf: Path, balance: bool):
    from robotfb.robots.urdf import UrdfRobot

    return UrdfRobot(path=str(urdf), frame="tool", task="planar", axes="xz",
                     gravity=(0.0, 0.0, -9.8), q0=(0.4, 0.4), balance_inertia=balance)  # fmt: skip


def test_the_xarm6_link_is_refused_with_the_way_out(tmp_path):
    urdf = _urdf(tmp_path / "arm.urdf", np.diag(XARM))
    err = run(["simulate", "-c", _config(tmp_path, urdf)], 2, "link 'link2'").stderr
    assert "violate the triangle inequality I3 <= I1 + I2 by 0.76%" in err
    assert "[robot] balance_inertia = true replaces them by their mean" in err
    assert "MuJoCo's balanceinertia" in err


def test_the_xarm6_link_runs_with_balance_inertia(tmp_path):
    urdf = _urdf(tmp_path / "arm.urdf", np.diag(XARM))
    out = run(["simulate", "-c", _config(tmp_path, urdf, "balance_inertia = true")], 0).stdout
    assert "completed" in out
    assert f"link2: principal moments 0.003058, 0.02364, 0.0269 -> {MEAN:.4g} kg m^2" in out
    run(["simulate", "-c", _config(tmp_path, urdf), "--set", "robot.balance_inertia=true"], 0)


@pytest.mark.parametrize("tensor", [np.diag(XARM), _rotated(XARM), _rotated((0.01, 0.01, 0.05))])
def test_balanced_dynamics_equal_a_hand_written_mean(tmp_path, tensor):
    """MuJoCo's rule: all three principal moments become their mean; the tensor is then mean * I
    in any frame (the trace kept), written here by hand into a second URDF."""
    mean = float(np.trace(tensor) / 3)
    fixed = _robot(_urdf(tmp_path / "a.urdf", tensor), True)
    hand = _robot(_urdf(tmp_path / "b.urdf", mean * np.eye(3)), False)
    for q in ([0.4, 0.4], [1.3, -0.2], [-2.0, 2.5]):
        q = np.array(q)
        np.testing.assert_allclose(fixed.mass(q), hand.mass(q), rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(fixed.gravity(q), hand.gravity(q), rtol=1e-13, atol=1e-13)
    assert "balance_inertia" in fixed.defaults


def test_balance_inertia_leaves_a_valid_urdf_alone(tmp_path):
    urdf = _urdf(tmp_path / "a.urdf", np.diag([0.13, 0.13, 0.13]))
    on, off = _robot(urdf, True), _robot(urdf, False)
    for q in ([0.4, 0.4], [1.3, -0.2]):
        np.testing.assert_array_equal(on.mass(np.array(q)), off.mass(np.array(q)))
    assert "balance_inertia" not in on.defaults


def test_a_tensor_that_is_not_positive_is_still_refused(tmp_path):
    urdf = _urdf(tmp_path / "arm.urdf", np.diag([0.01, 0.02, -0.03]))
    run(["simulate", "-c", _config(tmp_path, urdf, "balance_inertia = true")], 2,
        "is not positive semi-definite")  # fmt: skip


def test_mujoco_balances_the_same_way(tmp_path):
    mujoco = pytest.importorskip("mujoco")
    urdf = _urdf(tmp_path / "arm.urdf", np.diag(XARM))
    spec = mujoco.MjSpec.from_file(str(urdf))
    spec.compiler.balanceinertia = True
    model = spec.compile()
    body = model.body("link2").id
    np.testing.assert_allclose(model.body_inertia[body], [MEAN] * 3, rtol=1e-12)


# -- the up-front time estimate -----------------------------------------------------------------


def test_the_step_costs_are_the_measured_ones():
    from robotfb.sim import engine

    rows = json.loads((HERE.parent / "benchmarks" / "step_cost.json").read_text())["rows"]
    measured = {(r["robot"], r["engine"]): r["per plant step [ns]"] * 1e-9 for r in rows}
    assert engine.STEP_COST_MEASURED[0] == pytest.approx(measured["planar2", "fast"], rel=0.05)
    assert engine.STEP_COST_MEASURED[1] == pytest.approx(measured["planar2", "reference"], rel=0.05)
    # the compiled cost grows at least as (n / 2)^2: the scaling keeps the estimate a lower bound
    for robot in ("ur5", "panda"):
        n = next(r["joints"] for r in rows if r["robot"] == robot)
        assert measured[robot, "fast"] >= measured["planar2", "fast"] * (n / 2) ** 2
        assert measured[robot, "reference"] >= measured["planar2", "reference"]


@pytest.mark.parametrize(("robot", "compiled"), [("planar2", True), ("planar2", False)])
def test_the_estimate_is_steps_times_the_cost(robot, compiled, monkeypatch):
    from robotfb.sim import engine
    from robotfb.sim.build import as_setup

    setup = as_setup({"robot": {"name": robot}, "simulation": {"duration": 1.0, "substeps": 3}})
    monkeypatch.setattr(engine, "MAX_SECONDS", 1e-12)
    with pytest.raises(ConfigError, match="plant steps: at least") as info:
        engine.check_size(setup, compiled)
    hours = float(str(info.value).split("at least ")[1].split(" h")[0])
    cost = engine.STEP_COST_MEASURED[0 if compiled else 1] / engine.STEP_COST_SAFETY
    assert hours == pytest.approx(1001 * 3 * cost / 3600, rel=1e-2)
