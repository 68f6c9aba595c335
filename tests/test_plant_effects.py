"""Plant effects (robotfb.robots.plant_effects): energy balance with dissipation for Coulomb
friction and the joint stops (planar2's closed-form potential; Pinocchio's energies for a URDF
robot), rotor inertia against a dense solve of Pinocchio's CRBA and RNEA, counted stop
entries, and the configuration: off by default, the controller's model untouched."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import robotfb
from robotfb.cli import app
from robotfb.errors import ConfigError
from robotfb.kernels import kernel
from robotfb.robots.planar2 import Planar2
from robotfb.robots.plant_effects import EffectsPlant
from robotfb.sim.build import as_setup
from robotfb.sim.integrators import integrator_work, rk4

URDF = Path(__file__).resolve().parent.parent / "examples" / "planar2.urdf"


@kernel
def _steps(K, P, W, q, v, tau, h, S, Q, V):
    """RK4 steps of the plant family from ``(q, v)`` with tau held; rows of Q, V: every step."""
    for j in range(Q.shape[0]):
        if j > 0 and not rk4(K, P, W, q, v, tau, h, S):
            return False
        for i in range(q.size):
            Q[j, i], V[j, i] = q[i], v[i]
    return True


def _fall(plant, q0, h, steps):
    """Unforced motion from rest (tau = 0) by the plant family's RK4 step (compiled, as in
    the driver); q, v at every step."""
    n = plant.n
    Q, V = np.empty((steps + 1, n)), np.empty((steps + 1, n))
    W = plant.work()
    ok = _steps(plant.kernels, plant.params, W, np.array(q0, float), np.zeros(n), np.zeros(n),
                h, integrator_work(n), Q, V)  # fmt: skip
    assert ok
    return Q, V, W


def _stop_terms(q, v, lo, hi, k, d):
    pen = np.maximum(q - hi, 0) + np.minimum(q - lo, 0)
    inside = pen != 0
    return 0.5 * k * (pen**2).sum(-1), d * (inside * v**2).sum(-1)


def _balance(E, Pw, h):
    """``E(0) - E(T)`` and the trapezoid integral of the dissipated power ``Pw``."""
    return E[0] - E[-1], h * (Pw.sum() - 0.5 * (Pw[0] + Pw[-1]))


def _planar2_balance(fc, R, stops, h, seconds=1.2):
    inner = Planar2()
    vs, k, d = 0.05, 2e3, 5.0
    lo, hi = stops if stops is not None else (np.full(2, -np.inf), np.full(2, np.inf))
    fc, R = np.array(fc), np.array(R)
    plant = EffectsPlant(inner, fc, vs, stops, k, d, R, {})
    Q, V, W = _fall(plant, (0.4, 0.4), h, round(seconds / h))
    p1, p2, p3, p4, p5 = inner.p
    c2 = np.cos(Q[:, 1])
    m11, m12, m22 = p2 + p3 + 2 * p1 * c2 + R[0], p2 + p1 * c2, p2 + R[1]  # (60) + R
    kin = 0.5 * (m11 * V[:, 0] ** 2 + 2 * m12 * V[:, 0] * V[:, 1] + m22 * V[:, 1] ** 2)
    U = p4 * np.sin(Q[:, 0]) + p5 * np.sin(Q[:, 0] + Q[:, 1])  # G = dU/dq (62)
    spring, damper = _stop_terms(Q, V, lo, hi, k, d)
    E = kin + U + spring
    Pw = (np.diag(inner.Fd) * V**2).sum(1) + (fc * np.tanh(V / vs) * V).sum(1) + damper
    lost, dissipated = _balance(E, Pw, h)
    return lost, dissipated, W


def test_energy_balance_planar2_coulomb_rotor():
    lost, dissipated, _ = _planar2_balance((1.5, 0.8), (0.05, 0.02), None, 2e-4)
    assert dissipated > 5.0
    assert lost == pytest.approx(dissipated, rel=1e-7)  # RK4 and trapezoid errors only


def test_energy_balance_planar2_stops():
    """The stops' force has a kink at contact: RK4 and the quadrature lose their order there,
    so the balance holds to about 1e-4 (1e-3 asserted) at h = 50 us."""
    stops = (np.array([-1.2, -0.6]), np.array([2.0, 0.6]))
    lost, dissipated, W = _planar2_balance((1.5, 0.8), (0.05, 0.02), stops, 5e-5)
    assert W.events.sum() >= 2 and dissipated > 5.0  # the stops were hit
    assert lost == pytest.approx(dissipated, rel=1e-3)
    # without the stops' terms in E and in the dissipation the balance is off by far more
    free, free_dis, _ = _planar2_balance((1.5, 0.8), (0.05, 0.02), None, 5e-5)
    assert abs((lost - dissipated) - (free - free_dis)) < 1e-3 * dissipated
    assert abs(lost - free) > 0.1


def test_energy_balance_urdf_by_pinocchio():
    import pinocchio as pin

    inner = robotfb.registry.robots.load("urdf")(None, None, path=str(URDF))
    model, data = inner.model, inner.model.createData()
    fc, vs, R = np.array([1.0, 0.5]), 0.05, np.array([0.03, 0.01])
    plant = EffectsPlant(inner, fc, vs, None, 1.0, 0.0, R, {})
    h = 2e-4
    Q, V, _ = _fall(plant, (0.4, 0.4), h, 3000)

    E = np.array([
        pin.computeKineticEnergy(model, data, q, v) + 0.5 * (R * v * v).sum()
        + pin.computePotentialEnergy(model, data, q) for q, v in zip(Q, V, strict=True)
    ])  # fmt: skip
    Pw = (np.diag(inner.Fd) * V**2).sum(1) + (fc * np.tanh(V / vs) * V).sum(1)
    lost, dissipated = _balance(E, Pw, h)
    assert dissipated > 2.0
    assert lost == pytest.approx(dissipated, rel=1e-7)


def test_rotor_inertia_and_coulomb_against_dense_pinocchio():
    import pinocchio as pin

    inner = robotfb.registry.robots.load("urdf")(None, None, path=str(URDF))
    model, data = inner.model, inner.model.createData()
    fc, R = np.array([0.7, 0.3]), np.array([0.2, 0.1])
    plant = EffectsPlant(inner, fc, 0.02, None, 1.0, 0.0, R, {})
    rng = np.random.default_rng(4)
    for _ in range(5):
        q, v, tau = rng.normal(size=2), rng.normal(size=2), rng.normal(size=2)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T + np.diag(R)
        b = pin.rnea(model, data, q, v, np.zeros(2)) + inner.Fd @ v + fc * np.tanh(v / 0.02)
        assert np.allclose(
            plant.forward_dynamics(q, v, tau), np.linalg.solve(M, tau - b), atol=1e-10
        )
        assert np.allclose(plant.mass(q), M, atol=1e-12)
    # planar2 (closed-form M), Coulomb only: the family's own accel with tau - tau_c
    p2 = Planar2()
    fx = EffectsPlant(p2, fc, 0.02, None, 1.0, 0.0, np.zeros(2), {})
    q, v, tau = np.array([0.3, -0.7]), np.array([0.5, -0.01]), np.array([1.0, 2.0])
    want = p2.forward_dynamics(q, v, tau - fc * np.tanh(v / 0.02))
    assert np.allclose(fx.forward_dynamics(q, v, tau), want, rtol=1e-13)


def test_stop_entries_are_counted():
    inner = Planar2()
    lo, hi = np.array([-1.0, -0.3]), np.array([3.0, 0.3])
    plant = EffectsPlant(inner, np.zeros(2), 0.01, (lo, hi), 5e3, 20.0, np.zeros(2), {})
    Q, _, W = _fall(plant, (0.4, 0.1), 2e-4, 10000)
    beyond = (Q[:-1] > hi) | (Q[:-1] < lo)  # the configurations the steps started from
    entries = (beyond[1:] & ~beyond[:-1]).sum(0) + beyond[0]
    assert W.events.tolist() == entries.tolist() and entries.sum() >= 2
    depth = np.maximum(Q[:-1] - hi, lo - Q[:-1]).max(0)
    assert np.allclose(W.depth, np.maximum(depth, 0.0))
    report = plant.run_report(W)
    assert report["joint stop entries"] == entries.tolist()


def test_default_plant_is_the_model_and_effects_stay_off_the_model():
    s = as_setup({})
    assert s.blocks.plant is s.blocks.model and s.blocks.actuator is None
    s = as_setup({"plant": {"coulomb": [0.5, 0.2], "rotor_inertia": 0.01}})
    plant, model = s.blocks.plant, s.blocks.model
    assert isinstance(plant, EffectsPlant) and plant.inner is model
    assert plant.params.inner is not None and model.params == Planar2().params
    q = np.array([0.4, 0.4])
    assert np.allclose(plant.mass(q) - model.mass(q), np.diag([0.01, 0.01]))
    r = robotfb.simulate({"plant": {"coulomb": 0.5}, "simulation": {"duration": 0.2}})
    eff = r.settings["robot parameters"]["plant effects (not in the controller's model)"]
    assert eff["Coulomb friction Fc [N m]"] == [0.5, 0.5] and r.completed
    # the same run without the effect differs (the plant felt it)
    r0 = robotfb.simulate({"simulation": {"duration": 0.2}})
    assert not np.array_equal(r.q, r0.q)


def test_urdf_friction_attribute(tmp_path):
    text = URDF.read_text().replace('friction="0"', 'friction="0.3"')
    f = tmp_path / "arm.urdf"
    f.write_text(text)
    s = as_setup({"robot": {"name": "urdf", "path": str(f)}, "plant": {"coulomb": "urdf"}})
    assert s.blocks.plant.params.fc.tolist() == [0.3, 0.3]
    assert s.blocks.plant.effects()["Coulomb from"] == "URDF <dynamics friction>"
    s = as_setup({"robot": {"name": "urdf", "path": str(f)}, "plant": {"joint_limits": True}})
    assert s.blocks.plant.params.hi.tolist() == [6.2832, 6.2832]


@pytest.mark.parametrize(
    ("plant", "match"),
    [
        ({"coulomb": "urdf"}, r'\[plant -> coulomb\] "urdf" needs a URDF robot'),
        ({"coulomb": -1.0}, r"\[plant -> coulomb\] must be >= 0"),
        ({"coulomb": [1, 2, 3]}, r"\[plant -> coulomb\]"),
        ({"joint_limits": True}, r"\[plant -> joint_limits\] robot 'planar2' has no joint limits"),
        ({"joint_limits": True, "limit_lower": [1, 1], "limit_upper": [0, 2]}, "must exceed"),
        ({"coulomb": "lots"}, r"plant -> coulomb"),
        ({"torque_rate_limit": 0}, r"plant -> torque_rate_limit"),
    ],
)
def test_bad_plant_values(plant, match):
    with pytest.raises(ConfigError, match=match):
        as_setup({"plant": plant})


def test_cli_set_plant_key():
    runner = CliRunner()
    res = runner.invoke(app, ["simulate", "--duration", "0.05", "--set", "plant.coulomb=-1"])
    assert res.exit_code == 2 and "plant -> coulomb" in res.output
    assert len(res.output.strip().splitlines()) == 1
    res = runner.invoke(app, ["simulate", "--duration", "0.05", "--set", "plant.coulomb=0.2",
                              "--json"])  # fmt: skip
    assert res.exit_code == 0, res.output
    assert "Coulomb friction Fc [N m]" in res.output
