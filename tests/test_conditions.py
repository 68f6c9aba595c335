"""Theorem 1's conditions: zeta_N, the Nd = N(z = 0) identity, Omega2, R, and the boundaries."""

import math

import numpy as np
import pytest

from robotfb.analysis.conditions import (
    Bounds,
    check_gains,
    evaluate,
    initial_z,
    kn_interval,
    loop_terms,
    state_from,
    suggest_gains,
)
from robotfb.analysis.desired import desired_motion
from robotfb.config import RunConfig
from robotfb.sim.build import build


@pytest.fixture(scope="module")
def setup():
    return build(RunConfig())


@pytest.fixture(scope="module")
def motion(setup):
    return desired_motion(setup.model, setup.trajectory, setup.q0, 60.0, 0.01)


def test_zeta_against_finite_differences(setup, motion):
    """qd by IK on a fine grid, differentiated numerically, gives the same maxima."""
    h = 1e-3
    t = np.arange(0, 60 + h / 2, h)
    xd = setup.trajectory.derivatives(t, 0)[0]
    q = np.empty((t.size, 2))
    guess = setup.q0
    for i in range(t.size):
        q[i] = guess = setup.model.inverse_kinematics(xd[:, i], guess)
    d2 = (q[2:] - 2 * q[1:-1] + q[:-2]) / h**2
    d3 = (q[4:] - 2 * q[3:-1] + 2 * q[1:-3] - q[:-4]) / (2 * h**3)
    np.testing.assert_allclose(np.abs(motion.qd2).max(0), np.abs(d2).max(0), rtol=1e-4)
    np.testing.assert_allclose(np.abs(motion.qd3).max(0), np.abs(d3).max(0), rtol=1e-3)
    # and the values themselves along the grid
    np.testing.assert_allclose(motion.qd2[1000], d2[10000 - 1], rtol=1e-4, atol=1e-9)


@pytest.mark.parametrize("i", [0, 1234, 4321, 6000])
def test_Nd_is_N_at_z_zero(setup, motion, i):
    """At z = 0 (e = r = qt = s = 0), N of the real controller and dynamics equals qd''."""
    st = state_from(setup, float(motion.t[i]), motion.qd[i], np.zeros(2), np.zeros(2), np.zeros(2))
    np.testing.assert_allclose(st.dq, motion.qd1[i], atol=1e-12)  # r = 0 means q' = qd'
    np.testing.assert_allclose(np.abs(st.z).max(), 0.0, atol=1e-12)
    N, omega2 = loop_terms(setup, st)
    np.testing.assert_allclose(N, motion.qd2[i], rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(omega2, 0.0, atol=1e-14)


def test_omega2_satisfies_eq31(setup):
    """M r' = -Vm(q, q') r - tau + Omega1 + Omega2 (31), with r' by finite differences."""
    m, ctrl, a = setup.model, setup.controller, setup.gains.alpha
    t = 3.0
    q, r, qt, s = (
        np.array([0.5, 0.9]),
        np.array([0.2, -0.1]),
        np.array([0.05, -0.02]),
        np.array([0.3, 0.1]),
    )
    st = state_from(setup, t, q, r, qt, s)
    ctx = ctrl.context(t, st.q)
    tau = ctrl.torque(ctx, st.q, st.qh, st.dqh)
    qdd = setup.plant.forward_dynamics(st.q, st.dq, tau)

    def r_of(tt, qq, vv):
        xd, xd1 = setup.trajectory.derivatives(tt, 1)
        x, J = m.kinematics(qq)
        return np.linalg.solve(J, xd1 + a * (xd - x)) - vv  # (28)

    h = 1e-6
    r_dot = (
        r_of(t + h, st.q + h * st.dq, st.dq + h * qdd)
        - r_of(t - h, st.q - h * st.dq, st.dq - h * qdd)
    ) / (2 * h)
    omega1 = tau - setup.gains.Kc * (ctx.w - st.dqh + a * qt) - ctx.J.T @ ctx.e  # from (37)
    _, omega2 = loop_terms(setup, st)
    lhs = m.mass(st.q) @ r_dot
    rhs = -m.coriolis(st.q, st.dq) @ r - tau + omega1 + omega2
    np.testing.assert_allclose(lhs, rhs, rtol=1e-6, atol=1e-6)


def test_region_radius_by_hand(setup):
    z0, _ = initial_z(setup)
    e0, r0, qt0, s0 = np.split(z0, 4)
    np.testing.assert_allclose(qt0, [0.4, 0.4])
    # qh'(0) = y0 + Ko1 qt0 + Kc q0 = 0 + 16 + 4 = 20; s0 = q'(0) - qh'(0) + alpha qt0 = -19.6
    np.testing.assert_allclose(s0, [-19.6, -19.6])
    c = check_gains(setup, samples=50, local_starts=0)
    b = c.bounds
    dm = desired_motion(setup.model, setup.trajectory, setup.q0, 0.0)
    Nd0 = dm.qd2[0]
    zeta_P = 5 * 0.4 * 2 - qt0 @ Nd0  # (47)
    assert b.zeta_P == pytest.approx(zeta_P)
    V0 = 0.5 * (e0 @ e0 + r0 @ setup.model.mass(setup.q0) @ r0 + qt0 @ qt0 + s0 @ s0) + zeta_P
    assert b.V0 == pytest.approx(V0)
    assert b.radius == pytest.approx(math.sqrt(V0 / (0.5 * min(1.0, b.mass_eig[0]))))
    assert b.radius >= b.z0  # z(0) is inside its own region


def test_rho_estimates_bound_the_ratio_at_z0(setup):
    """The sampled sup is at least the ratio at a state of the region: z(0) itself."""
    c = check_gains(setup, samples=300, seed=3)
    q0 = setup.q0
    z0, _ = initial_z(setup)
    _, r0, qt0, s0 = np.split(z0, 4)
    st = state_from(setup, 0.0, q0, r0, qt0, s0)
    np.testing.assert_allclose(st.z, z0, atol=1e-12)
    N, om2 = loop_terms(setup, st)
    dm = desired_motion(setup.model, setup.trajectory, setup.q0, 0.0)
    assert c.bounds.rho_o >= np.linalg.norm(N - dm.qd2[0]) / np.linalg.norm(z0)
    assert c.bounds.rho_c >= np.linalg.norm(om2) / np.linalg.norm(z0)
    # reproducible with the seed
    again = check_gains(setup, samples=300, seed=3)
    assert again.bounds.rho_o == c.bounds.rho_o and again.bounds.rho_c == c.bounds.rho_c


def _bounds(rho_o, rho_c):
    return Bounds(
        radius=1.0,
        radius_source="test",
        z0=0.5,
        V0=1.0,
        zeta_P=0.0,
        lambda_1=0.5,
        mass_eig=(1.0, 2.0),
        rho_o=rho_o,
        rho_c=rho_c,
        sigma_floor=0.1,
        sigma_path=0.2,
        samples=0,
        valid_samples=0,
        seed=0,
        local_evaluations=0,
    )


def _setup_with(alpha, Ko1, Ko3, Kc):
    return build(
        RunConfig.model_validate({"gains": {"alpha": alpha, "Ko1": Ko1, "Ko3": Ko3, "Kc": Kc}})
    )


EPS = 1e-6
Z1, Z2 = np.array([0.3, 0.2]), np.array([0.4, 0.1])


@pytest.mark.parametrize("sign", [+1, -1])
def test_48_boundary(sign):
    alpha = 2.0
    need = Z1 + Z2 / alpha  # [0.5, 0.25]
    s = _setup_with(alpha, 40, (need + sign * EPS).tolist(), 10)
    c = evaluate(s, Z1, Z2, _bounds(1.0, 1.0), kn=1.0)
    rows = [x for x in c.conditions if x.name.startswith("(48)")]
    assert [x.holds for x in rows] == [sign > 0, sign > 0]
    assert rows[0].rhs == pytest.approx(0.5) and rows[1].rhs == pytest.approx(0.25)


@pytest.mark.parametrize("sign", [+1, -1])
def test_51_boundary(sign):
    alpha, kn, rho_o = 1.0, 2.0, 3.0
    need_ko2 = alpha * (alpha + kn * rho_o**2)  # 19
    s = _setup_with(alpha, need_ko2 / alpha + alpha + sign * EPS, 5, 10)
    c = evaluate(s, Z1, Z2, _bounds(rho_o, 0.5), kn=kn)
    row = next(x for x in c.conditions if x.name == "(51)")
    assert row.rhs == pytest.approx(19.0) and row.holds is (sign > 0)


@pytest.mark.parametrize("sign", [+1, -1])
def test_52_boundary(sign):
    alpha, kn, rho_c = 1.0, 0.75, 2.0
    need_kc = alpha + kn * rho_c**2  # 4
    s = _setup_with(alpha, 40, 5, need_kc + sign * EPS)
    c = evaluate(s, Z1, Z2, _bounds(0.1, rho_c), kn=kn)
    row = next(x for x in c.conditions if x.name == "(52)")
    assert row.rhs == pytest.approx(4.0) and row.holds is (sign > 0)


@pytest.mark.parametrize(("kn", "holds"), [(0.5, False), (0.5 + EPS, True), (0.4, False)])
def test_alpha_kn_boundary_is_strict(kn, holds):
    s = _setup_with(1.0, 40, 5, 10)
    c = evaluate(s, Z1, Z2, _bounds(0.1, 0.1), kn=kn)
    assert next(x for x in c.conditions if x.name == "alpha > 1/(2 kn)").holds is holds


def test_kn_interval_closed_form():
    # lo = 1/(2 alpha) = 0.25; (51): kn <= (Ko2/alpha - alpha)/rho_o^2 = (20/2 - 2)/4 = 2;
    # (52): kn <= (Kc - alpha)/rho_c^2 = (8 - 2)/4 = 1.5
    assert kn_interval(2.0, 20.0, 8.0, 2.0, 2.0) == pytest.approx((0.25, 1.5))
    assert kn_interval(2.0, 20.0, 2.5, 2.0, 2.0) is None  # (52) bound 0.125 < 0.25
    assert kn_interval(2.0, 3.0, 8.0, 2.0, 2.0) is None  # Ko2 < alpha^2: (51) impossible


def test_paper_gains_verdict(setup):
    """The paper's gains satisfy (48) but fail (51)-(52) on the region their initial
    conditions define (and the simulation converges anyway: sufficient, not necessary)."""
    c = check_gains(setup, samples=500)
    by = {x.name: x for x in c.conditions}
    assert by["(48) joint 1"].holds and by["(48) joint 2"].holds
    assert not by["(51)"].holds and not by["(52)"].holds
    assert c.kn_interval is None
    assert by["Ko2 = alpha (Ko1 - alpha I)"].holds and by["positive definite"].holds


def test_suggest_at_rest_finds_gains_that_pass():
    s = build(RunConfig.model_validate({"initial": {"observer_init": "at-rest"}}))
    sug = suggest_gains(s, samples=300)
    assert sug.found
    assert sug.check.holds
    # the snippet is valid configuration text and reproduces the gains
    import tomllib

    data = tomllib.loads(sug.toml())
    s2 = build(
        RunConfig.model_validate({"gains": data["gains"], "initial": {"observer_init": "at-rest"}})
    )
    assert s2.gains.Kc.tolist() == pytest.approx(np.broadcast_to(sug.gains["Kc"], 2).tolist())
    # what such gains do: (51) drives Ko1 ~ 1e5-1e6, far beyond what a 1 kHz observer can run
    assert sug.gains["Ko1"] * s.config.simulation.dt > 2
    from robotfb import simulate

    r = simulate(
        {
            "gains": data["gains"],
            "initial": {"observer_init": "at-rest"},
            "simulation": {"duration": 1.0},
        }
    )
    assert not r.completed and r.stop_time < 0.1


def test_suggest_default_init_reports_growing_region(setup):
    sug = suggest_gains(setup, samples=200, max_iter=4)
    assert not sug.found
    assert "region grows with the gains" in sug.note


def test_suggest_with_alpha_search_gives_a_pasteable_snippet():
    """A non-round alpha: the snippet must read back as exactly the gains that were checked
    (Ko2 is left to the derivation, which the configuration enforces to 1e-9)."""
    import tomllib

    s = build(RunConfig.model_validate({"initial": {"observer_init": "at-rest"}}))
    sug = suggest_gains(s, samples=150, search_alpha=True, alphas=(0.35, 1.0))
    assert sug.found and sug.gains["alpha"] == 0.35
    data = tomllib.loads(sug.toml())["gains"]
    assert "Ko2" not in data
    s2 = build(RunConfig.model_validate({"gains": data, "initial": {"observer_init": "at-rest"}}))
    assert s2.gains.alpha == sug.gains["alpha"]
    np.testing.assert_array_equal(s2.gains.Ko1, np.broadcast_to(sug.gains["Ko1"], 2))
    np.testing.assert_allclose(s2.gains.Ko2, np.broadcast_to(sug.gains["Ko2"], 2), rtol=1e-12)
    # smaller alpha, much smaller observer gain than alpha = 1 (7.7e5)
    assert sug.gains["Ko1"] < 1e5
