"""Controllers as blocks (robotfb.control.base, paper, pd_gravity, computed_torque, slotine_li,
reference, conformance): every registered controller passes check_controller against its
equation evaluated independently; the null-space term; the registry and the listing."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from typer.testing import CliRunner

import robotfb
from robotfb import registry
from robotfb.cli import app
from robotfb.config import parse_config
from robotfb.context import BuildContext
from robotfb.control.base import ControllerBase
from robotfb.control.computed_torque import ComputedTorqueController
from robotfb.control.conformance import check_controller
from robotfb.control.gains import Gains
from robotfb.control.paper import PaperController
from robotfb.control.pd_gravity import PDGravityController
from robotfb.control.reference import REFERENCES, null_space_torque
from robotfb.control.slotine_li import SlotineLiController
from robotfb.robots.planar2 import Planar2
from robotfb.sim.build import build

BUILTIN = ("paper", "pd-gravity", "computed-torque", "slotine-li")


def _ctrl(name: str, robot=None, **opts):
    robot = robot or Planar2()
    n = robot.n
    gains = Gains.create(n, 1.0, 40.0, 5.0, 10.0)
    ctx = BuildContext(n=n, dt=1e-3, gains=gains, model=robot, q0=robot.default_q0())
    cls = registry.controllers.load(name)
    return cls(cls.Options(**opts), ctx)


def test_registry_lists_the_builtins():
    assert set(BUILTIN) <= set(registry.controllers.names())
    classes = (PaperController, PDGravityController, ComputedTorqueController,
               SlotineLiController)  # fmt: skip
    for name, cls in zip(BUILTIN, classes, strict=True):
        assert registry.controllers.load(name) is cls
        assert issubclass(cls, ControllerBase) and cls.name == name


@pytest.mark.parametrize("name", registry.controllers.names())
def test_every_registered_controller_conforms(name):
    ctrl = _ctrl(name)
    # a plugin brings its own independent torque as ``reference`` in its module
    own = getattr(sys.modules[type(ctrl).__module__], "reference", None)
    out = check_controller(ctrl, REFERENCES.get(name) or own)
    assert out["states"] == 5
    assert out["reference"] or own is None


def test_reference_catches_a_wrong_gain():
    """The independent check can fail: a controller whose record disagrees with its
    attributes (Kp doubled in the kernels' record) is caught."""
    ctrl = _ctrl("pd-gravity")
    ctrl.params = ctrl.params._replace(Kp=2 * ctrl.params.Kp)
    with pytest.raises(AssertionError, match="evaluated independently"):
        check_controller(ctrl, REFERENCES["pd-gravity"])


def test_pd_gravity_at_rest_on_target_is_gravity():
    ctrl = _ctrl("pd-gravity")
    q = ctrl.q0 + 0.1
    x, _ = ctrl.model.kinematics(q)
    z = np.zeros(2)
    np.testing.assert_allclose(ctrl.step(q, q, z, x, z, z), ctrl.model.gravity(q), rtol=1e-12)


def test_computed_torque_error_dynamics_closed_form():
    """Computed torque with the exact observer and the exact model: e'' + Kd e' + Kp e = 0,
    critically damped at omega: e(t) = (e0 + (e0' + omega e0) t) exp(-omega t) per coordinate
    (Siciliano et al. (8.118)); the sampled loop (torque held over dt = 1 ms, about omega dt / 2 =
    0.4 % of a delay) follows it to 3e-3 of |e0|, and not the curve of another omega."""
    cfg = {"controller": {"name": "computed-torque", "omega": 8.0}, "observer": {"name": "exact"},
           "simulation": {"duration": 0.6}}  # fmt: skip
    r = robotfb.simulate(cfg)
    s = build(parse_config(cfg))
    q0, dq0 = s.initial.q0, s.initial.dq0
    x0, J0 = s.blocks.model.kinematics(q0)
    xd, xd1, _ = s.blocks.trajectory.derivatives(0.0, 2)
    e0, de0 = xd - x0, xd1 - J0 @ dq0
    w = 8.0
    t = r.t[:, None]
    closed = (e0 + (de0 + w * e0) * t) * np.exp(-w * t)
    assert np.abs(e0).max() > 1e-3  # an initial error to follow
    np.testing.assert_allclose(r.e, closed, atol=3e-3 * np.abs(e0).max())
    other = (e0 + (de0 + 7.5 * e0) * t) * np.exp(-7.5 * t)
    assert np.abs(r.e - other).max() > 3e-3 * np.abs(e0).max()


def test_null_space_term_is_off_for_square_J_and_does_not_move_the_task():
    ctrl = _ctrl("computed-torque")  # planar2: square J
    assert not ctrl.params.ns.on
    assert "square" in ctrl.describe()["null space"]
    paper = _ctrl("paper")
    assert "off" in paper.describe()["null space"]


@pytest.fixture(scope="module")
def panda():
    from robotfb_stock.robots import Panda

    return Panda(Panda.Options(), BuildContext())


def test_null_space_on_a_redundant_arm(panda):
    """Panda (7 joints, 6 task rows): the term is on by default for every controller. The
    acceleration form is dynamically consistent: J M^-1 tau_ns = 0 to rounding (Khatib's N^T),
    while tau_ns itself is not small and an unweighted projection of the same torque would
    accelerate the task; the velocity form's nu is a self-motion: J nu = 0, nu not small."""
    from robotfb.control.reference import null_velocity

    ctrl = _ctrl("computed-torque", panda)
    assert ctrl.params.ns.on and "on:" in ctrl.describe()["null space"]
    for name in ("paper", "slotine-li", "pd-gravity"):
        assert _ctrl(name, panda).params.ns.on, name
    q = ctrl.q0 + 0.2
    qhd = np.full(7, 0.3)
    tau = null_space_torque(ctrl, q, qhd)
    _, J = panda.kinematics(q)
    M = panda.mass(q)
    acc = J @ np.linalg.solve(M, tau)
    assert np.abs(tau).max() > 1e-2
    assert np.abs(acc).max() < 1e-10 * np.abs(np.linalg.solve(M, tau)).max()
    ns = ctrl.params.ns
    z = M @ (ns.kp * (ns.qc - q) - ns.kd * qhd)
    plain = (np.eye(7) - np.linalg.pinv(J) @ J) @ z  # not inertia weighted: leaks
    assert np.abs(J @ np.linalg.solve(M, plain)).max() > 1e-3 * np.abs(np.linalg.solve(M, z)).max()
    paper = _ctrl("paper", panda)
    nu = null_velocity(paper, q)
    assert np.abs(nu).max() > 1e-3 and np.abs(J @ nu).max() < 1e-12 * np.abs(nu).max() + 1e-15
    for name in ("slotine-li", "paper", "pd-gravity", "computed-torque"):
        check_controller(_ctrl(name, panda), REFERENCES[name])
    off = _ctrl("paper", panda, null_space=False)
    assert not off.params.ns.on and "off: the arm is redundant" in off.describe()["null space"]
    check_controller(off, REFERENCES["paper"])


def test_paper_null_space_changes_nothing_for_square_J():
    """planar2: the term cannot be on (J square), so the paper's controller is (37) as
    written whatever null_space says: the same torque bit for bit."""
    q, qh, qhd = np.array([0.9, 1.1]), np.array([0.91, 1.08]), np.array([0.2, -0.3])
    a, b = _ctrl("paper"), _ctrl("paper", null_space=True)
    assert not a.params.ns.on and not b.params.ns.on
    ref = (np.array([0.5, 0.6]), np.array([0.1, 0.0]), np.array([0.0, 0.2]))
    assert np.array_equal(a.step(q, qh, qhd, *ref), b.step(q, qh, qhd, *ref))


def test_settings_name_the_controller():
    r = robotfb.simulate({"controller": {"name": "pd-gravity"}, "simulation": {"duration": 0.05}})
    assert r.settings["controller"] == "pd-gravity"
    p = r.settings["controller parameters"]
    assert "omega^2" in p["gains source"] and len(p["Kp [N/m]"]) == 2


@pytest.mark.parametrize("name", ["computed-torque", "pd-gravity"])
def test_task_pd_gains_from_omega_and_zeta_or_given(name):
    """The shared omega/zeta/Kp/Kd options (control.base.task_pd_*): computed torque's defaults
    are omega^2 and 2 zeta omega, pd-gravity's those times diag Lambda(q0), Lambda = (J M^-1
    J^T)^-1 from numpy; each controller keeps its own default omega and units; given Kp, Kd
    replace the defaults."""
    ctrl = _ctrl(name)
    _, J = ctrl.model.kinematics(ctrl.q0)
    lam = np.diag(np.linalg.inv(J @ np.linalg.inv(ctrl.model.mass(ctrl.q0)) @ J.T))
    omega, scale, kp_unit = (10.0, 1.0, "1/s^2") if name == "computed-torque" else (5.0, lam, "N/m")
    assert ctrl.options.omega == omega
    np.testing.assert_allclose(ctrl.Kp, omega**2 * scale * np.ones(2), rtol=1e-12)
    np.testing.assert_allclose(ctrl.Kd, 2.0 * omega * scale * np.ones(2), rtol=1e-12)
    ctrl = _ctrl(name, omega=3.0, zeta=0.5)
    np.testing.assert_allclose(ctrl.Kd, 3.0 * scale * np.ones(2), rtol=1e-12)
    assert "omega = 3 rad/s, zeta = 0.5" in ctrl.describe()["gains source"]
    ctrl = _ctrl(name, Kp=[7.0, 8.0], Kd=2.0)
    assert ctrl.Kp.tolist() == [7.0, 8.0] and ctrl.Kd.tolist() == [2.0, 2.0]
    assert ctrl.describe()["gains source"] == "given" and f"Kp [{kp_unit}]" in ctrl.describe()
    with pytest.raises(ValueError, match="Kp has 3 values but the task has 2 coordinates"):
        _ctrl(name, Kp=[1.0, 2.0, 3.0])


def test_unknown_controller_and_bad_option_name_their_place():
    from robotfb.errors import ConfigError, UnknownNameError

    with pytest.raises(UnknownNameError, match="did you mean 'paper'"):
        robotfb.simulate({"controller": {"name": "papr"}})
    with pytest.raises(ConfigError, match=r"controller -> omega"):
        robotfb.simulate({"controller": {"name": "pd-gravity", "omega": -1}})


def test_controllers_command_lists_them():
    res = CliRunner().invoke(app, ["controllers"])
    assert res.exit_code == 0, res.output
    for name in BUILTIN:
        assert name in res.output
    res = CliRunner().invoke(app, ["controllers", "--json"])
    assert '"robotfb.controllers"' in res.output


def test_null_space_stops_the_panda_self_motion_drift():
    """A short run of the issue's case (the full 120 s: benchmarks/null_space_drift.py): the
    Panda on its 10 s circle under computed torque drifts in its self-motion without the term and
    not with it, the task error no worse (within 5 %). Drift: q(10 s) - q(0), one period of the
    circle (the same task pose)."""
    out = {}
    for ns in (False, True):
        r = robotfb.simulate({"robot": {"name": "panda"}, "observer": {"name": "exact"},
                              "controller": {"name": "computed-torque", "null_space": ns},
                              "simulation": {"duration": 10.0}})  # fmt: skip
        assert r.completed
        e = np.linalg.norm(r.e, axis=1)[r.t >= 2.0]
        out[ns] = (np.abs(r.q[-1] - r.q[0]).max(), np.sqrt(np.mean(e**2)))
    assert out[False][0] > 0.02  # rad over one period (measured 0.037): what the term removes
    assert out[True][0] < 0.05 * out[False][0]
    assert out[True][1] < 1.05 * out[False][1]
