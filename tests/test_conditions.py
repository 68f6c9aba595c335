"""Theorem 1's conditions: zeta_N, the Nd = N(z = 0) identity, Omega2, R, and the boundaries."""

import math

import numpy as np
import pytest

from robotfb.config import RunConfig
from robotfb.sim.build import build
from robotfb.theorem.conditions import check_gains, decide, kn_interval
from robotfb.theorem.desired import desired_motion
from robotfb.theorem.sampled import loop_terms, state_from
from robotfb.theorem.suggest import initial_z, suggest_gains


@pytest.fixture(scope="module")
def setup():
    return build(RunConfig())


@pytest.fixture(scope="module")
def motion(setup):
    return desired_motion(setup.blocks.model, setup.blocks.trajectory, setup.initial.q0, 60.0, 0.01)


def test_zeta_against_finite_differences(setup, motion):
    """qd by IK on a fine grid, differentiated numerically, gives the same maxima."""
    h = 1e-3
    t = np.arange(0, 60 + h / 2, h)
    xd = setup.blocks.trajectory.derivatives(t, 0)[0]
    q = np.empty((t.size, 2))
    guess = setup.initial.q0
    for i in range(t.size):
        q[i] = guess = setup.blocks.model.inverse_kinematics(xd[:, i], guess)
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
    m, ctrl, a = setup.blocks.model, setup.blocks.controller, setup.blocks.gains.alpha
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
    qdd = setup.blocks.plant.forward_dynamics(st.q, st.dq, tau)

    def r_of(tt, qq, vv):
        xd, xd1 = setup.blocks.trajectory.derivatives(tt, 1)
        x, J = m.kinematics(qq)
        return np.linalg.solve(J, xd1 + a * (xd - x)) - vv  # (28)

    h = 1e-6
    r_dot = (
        r_of(t + h, st.q + h * st.dq, st.dq + h * qdd)
        - r_of(t - h, st.q - h * st.dq, st.dq - h * qdd)
    ) / (2 * h)
    omega1 = tau - setup.blocks.gains.Kc * (ctx.w - st.dqh + a * qt) - ctx.J.T @ ctx.e  # from (37)
    _, omega2 = loop_terms(setup, st)
    lhs = m.mass(st.q) @ r_dot
    rhs = -m.coriolis(st.q, st.dq) @ r - tau + omega1 + omega2
    np.testing.assert_allclose(lhs, rhs, rtol=1e-6, atol=1e-6)


def test_region_bracket_by_hand(setup):
    """V(0), zeta_P, R of (47), (53)-(54) by hand (floats) lie in the certified brackets."""
    z0, _ = initial_z(setup)
    e0, r0, qt0, s0 = np.split(z0, 4)
    np.testing.assert_allclose(qt0, [0.4, 0.4])
    # qh'(0) = y0 + Ko1 qt0 + Kc q0 = 0 + 16 + 4 = 20; s0 = q'(0) - qh'(0) + alpha qt0 = -19.6
    np.testing.assert_allclose(s0, [-19.6, -19.6])
    c = check_gains(setup, effort=0.02, sensitivity=False)
    b = c.bounds
    Nd0 = desired_motion(setup.blocks.model, setup.blocks.trajectory, setup.initial.q0, 0.0).qd2[0]
    zeta_P = 5 * 0.4 * 2 - qt0 @ Nd0  # (47)
    V0 = (
        0.5 * (e0 @ e0 + r0 @ setup.blocks.model.mass(setup.initial.q0) @ r0 + qt0 @ qt0 + s0 @ s0)
        + zeta_P
    )
    lam = 0.5 * 0.1127544  # lambda_min(M) at q2 = 0 (the exact value)
    for name, val in (("zeta_P", zeta_P), ("V(0)", V0), ("||z(0)||", np.linalg.norm(z0))):
        assert b[name].lo - 1e-9 <= val <= b[name].hi + 1e-9, name
    assert b["R"].lo <= math.sqrt(V0 / lam) * (1 + 1e-6) and b["R"].hi >= b["||z(0)||"].hi
    assert b["lambda_min(M)"].lo <= b["lambda_min(M)"].hi == pytest.approx(0.1127544, abs=1e-7)
    assert c.region["contains_q0"] and c.region["sigma_floor"] <= 0.10653


def _gains(alpha, Ko1, Ko3, Kc):
    return build(
        RunConfig.model_validate({"gains": {"alpha": alpha, "Ko1": Ko1, "Ko3": Ko3, "Kc": Kc}})
    ).blocks.gains


EPS = 1e-6
Z1, Z2 = [0.3, 0.2], [0.4, 0.1]


def _pt(z):
    return (z, z)


@pytest.mark.parametrize("sign", [+1, -1])
def test_48_boundary(sign):
    alpha = 2.0
    need = np.array(Z1) + np.array(Z2) / alpha  # [0.5, 0.25]
    g = _gains(alpha, 40, (need + sign * EPS).tolist(), 10)
    rows = decide(g, _pt(Z1), _pt(Z2), (1.0, 1.0), (1.0, 1.0), kn=1.0)[0]
    st = [x.status for x in rows if x.name.startswith("(48)")]
    assert st == (["holds"] * 2 if sign > 0 else ["fails"] * 2)


def test_48_bracket_straddling_is_undecided():
    g = _gains(1.0, 40, 0.5, 10)
    rows, *_, verdict = decide(g, ([0.3, 0.3], [0.6, 0.3]), _pt([0.0, 0.0]), (0.1, 0.1), _pt(0.1))
    assert rows[0].status == "undecided" and rows[1].status == "holds"
    assert verdict == "inconclusive"


@pytest.mark.parametrize("sign", [+1, -1])
def test_51_boundary(sign):
    alpha, kn, rho_o = 1.0, 2.0, 3.0
    need_ko2 = alpha * (alpha + kn * rho_o**2)  # 19
    g = _gains(alpha, need_ko2 / alpha + alpha + sign * EPS, 5, 10)
    rows = decide(g, _pt(Z1), _pt(Z2), _pt(rho_o), _pt(0.5), kn=kn)[0]
    row = next(x for x in rows if x.name == "(51)")
    assert row.rhs_hi == pytest.approx(19.0) and row.holds is (sign > 0)


@pytest.mark.parametrize("sign", [+1, -1])
def test_52_boundary(sign):
    alpha, kn, rho_c = 1.0, 0.75, 2.0
    need_kc = alpha + kn * rho_c**2  # 4
    g = _gains(alpha, 40, 5, need_kc + sign * EPS)
    rows = decide(g, _pt(Z1), _pt(Z2), _pt(0.1), _pt(rho_c), kn=kn)[0]
    row = next(x for x in rows if x.name == "(52)")
    assert row.rhs_hi == pytest.approx(4.0) and row.holds is (sign > 0)


@pytest.mark.parametrize(("kn", "holds"), [(0.5, False), (0.5 + EPS, True), (0.4, False)])
def test_alpha_kn_boundary_is_strict(kn, holds):
    g = _gains(1.0, 40, 5, 10)
    rows = decide(g, _pt(Z1), _pt(Z2), _pt(0.1), _pt(0.1), kn=kn)[0]
    assert next(x for x in rows if x.name == "alpha > 1/(2 kn)").holds is holds


def test_verdict_uses_upper_ends_for_pass_and_lower_ends_for_fail():
    g = _gains(1.0, 41, 5, 10)  # Ko2 = 40
    # kn must exceed 0.5; (52) allows kn <= (10 - 1)/rho_c^2
    pass_ = decide(g, _pt(Z1), _pt(Z2), (1.0, 2.0), (2.0, 3.0))
    assert pass_[4] == "pass" and pass_[3] is not None  # (10-1)/9 = 1 > 0.5
    undecided = decide(g, _pt(Z1), _pt(Z2), (1.0, 2.0), (2.0, 5.0))  # 9/25 < 0.5 < 9/4
    assert undecided[4] == "inconclusive" and undecided[3] is None
    fail = decide(g, _pt(Z1), _pt(Z2), (1.0, 2.0), (4.5, 5.0))  # 9/20.25 < 0.5
    assert fail[4] == "fail"
    unbounded = decide(g, _pt(Z1), _pt(Z2), (1.0, math.inf), (2.0, 3.0))
    assert unbounded[4] == "inconclusive"


def test_kn_interval_closed_form():
    # lo = 1/(2 alpha) = 0.25; (51): kn <= (Ko2/alpha - alpha)/rho_o^2 = (20/2 - 2)/4 = 2;
    # (52): kn <= (Kc - alpha)/rho_c^2 = (8 - 2)/4 = 1.5
    assert kn_interval(2.0, 20.0, 8.0, 2.0, 2.0) == pytest.approx((0.25, 1.5))
    assert kn_interval(2.0, 20.0, 2.5, 2.0, 2.0) is None  # (52) bound 0.125 < 0.25
    assert kn_interval(2.0, 3.0, 8.0, 2.0, 2.0) is None  # Ko2 < alpha^2: (51) impossible
    assert kn_interval(2.0, 20.0, 8.0, math.inf, 2.0) is None


def _ratio_at(setup, state):
    """rho_o and rho_c ratios of the real controller/plant code at a reported witness state."""
    st = state_from(
        setup, state["t"][0], np.array(state["q"]), *(np.array(state[k]) for k in ("r", "qt", "s"))
    )
    N, om = loop_terms(setup, st)
    xd = setup.blocks.trajectory.derivatives(st.t, 3)
    qd = setup.blocks.model.inverse_kinematics(xd[0], setup.initial.q0)
    from robotfb.theorem.desired import joint_derivatives

    Nd = joint_derivatives(setup.blocks.model, qd, *xd[1:])[1]
    nz = np.linalg.norm(st.z)
    return np.linalg.norm(N - Nd) / nz, np.linalg.norm(om) / nz, nz


def test_paper_gains_fail_with_witnesses(setup):
    """The paper's gains satisfy (48) but fail (51)-(52) on their region, certified: the
    witnesses are admissible states where the real closed loop attains the lower bounds."""
    c = check_gains(setup, effort=0.05, sensitivity=False)
    assert c.verdict == "fail" and c.exit_code == 1 and c.method == "certified"
    by = {x.name: x for x in c.conditions}
    assert by["(48) joint 1"].holds and by["(48) joint 2"].holds
    assert by["(51)"].status == "fails" and by["(52)"].status == "fails"
    assert c.kn_interval is None
    for k, idx in (("rho_o", 0), ("rho_c", 1)):
        w = c.witnesses[k]
        ratios = _ratio_at(setup, w["state"])
        assert ratios[idx] == pytest.approx(w["certified_value"], rel=1e-7)
        assert ratios[2] <= c.bounds["R"].lo
        assert c.bounds[k].lo == w["certified_value"] <= c.bounds[k].hi
    # the independent bracket at the old floor 0.177: rho_c >= 16.07 there; with the
    # floor at sigma_min(J(q0)) = 0.1065 the region is larger, so rho_c is larger still
    assert c.bounds["rho_c"].lo > 16.07


def test_old_example_gains_no_longer_pass():
    """The previous examples/theorem_gains.toml (sampled bounds said "holds") fails."""
    s = build(
        RunConfig.model_validate(
            {
                "initial": {"observer_init": "at-rest"},
                "gains": {"alpha": 1, "Ko1": 772400, "Ko3": [0.03632, 0.02522], "Kc": 117.4},
            }
        )
    )
    c = check_gains(s, effort=0.05, sensitivity=False)
    assert c.verdict in ("fail", "inconclusive") and c.verdict != "pass"
    assert c.bounds["rho_c"].lo > 15.674  # the witness, in the smaller region


def test_suggest_default_init_reports_growing_region(setup):
    sug = suggest_gains(setup, effort=0.1, max_iter=2)
    assert not sug.found
    assert "region grows with the gains" in sug.note


def test_model_differing_from_plant_is_not_applicable():
    s = build(RunConfig.model_validate({"model": {"p2": 0.5}}))
    c = check_gains(s)
    assert c.verdict == "not applicable" and c.exit_code == 3 and "differs" in c.reasons[0]


def test_unbounded_region_never_passes():
    s = build(RunConfig.model_validate({"initial": {"observer_init": "at-rest"}}))
    c = check_gains(s, radius=math.inf, effort=0.02, sensitivity=False)
    assert c.verdict != "pass" and "unbounded" in " ".join(c.reasons)


def test_floor_excluding_q0_never_passes():
    s = build(RunConfig.model_validate({"initial": {"observer_init": "at-rest"}}))
    c = check_gains(s, sigma_floor=0.3, effort=0.02, sensitivity=False)
    assert c.verdict != "pass" and "excludes q(0)" in " ".join(c.reasons)


def test_inconclusive_reports_the_gap():
    """Gains between the brackets: INCONCLUSIVE (exit 3), the open rows named with numbers."""
    s = build(
        RunConfig.model_validate(
            {"initial": {"observer_init": "at-rest"}, "gains": {"Ko1": 1e9, "Kc": 940.0}}
        )
    )
    c = check_gains(s, effort=0.02, sensitivity=False)
    # (52) at kn -> 1/2 needs Kc > 1 + rho_c^2 / 2 with rho_c in [42.35, ...]: 940 is above the
    # lower end's 898 and below what the coarse upper end (effort 0.02) needs
    assert c.verdict == "inconclusive" and c.exit_code == 3, c.bounds["rho_c"]
    assert any(g.startswith("(52): 940 vs [") for g in c.gap)
    assert c.as_dict()["gap"] == c.gap


# -- verdicts at the edges (issue 26, item 2) -----------------------------------------------


def _edge_gains(alpha=1.0):
    from types import SimpleNamespace

    a = alpha
    return SimpleNamespace(
        alpha=a,
        Ko1=np.array([10.0, 10.0]),
        Ko2=a * (np.array([10.0, 10.0]) - a),
        Ko3=np.array([5.0, 5.0]),
        Kc=np.array([50.0, 50.0]),
    )


def test_fixed_kn_at_equality_fails_exactly():
    """alpha > 1/(2 kn) is strict: at kn = 1/(2 alpha) it fails (FAIL, not INCONCLUSIVE), one
    ulp above it holds; (51), (52) are easy with rho = 0."""
    g = _edge_gains(1.0)
    z = ([0.0, 0.0], [0.0, 0.0])
    rows, _, _, _, verdict = decide(g, z, z, (0.0, 0.0), (0.0, 0.0), kn=0.5)
    half = next(r for r in rows if r.name == "alpha > 1/(2 kn)")
    assert (half.status, verdict) == ("fails", "fail")
    rows, _, _, _, verdict = decide(g, z, z, (0.0, 0.0), (0.0, 0.0), kn=math.nextafter(0.5, 1))
    assert next(r for r in rows if r.name == "alpha > 1/(2 kn)").status == "holds"
    assert verdict == "pass"
    # an alpha whose 1/(2 alpha) rounds: decided on the exact rationals, not the rounded rhs
    a = 0.1
    kn_eq = 1 / (2 * a)  # 5.000000000000000 (rounded); 2 * 0.1 * 5.0 > 1 in rationals
    rows, _, _, _, _ = decide(_edge_gains(a), z, z, (0.0, 0.0), (0.0, 0.0), kn=kn_eq)
    from fractions import Fraction

    want = "holds" if 2 * Fraction(a) * Fraction(kn_eq) > 1 else "fails"
    assert next(r for r in rows if r.name == "alpha > 1/(2 kn)").status == want


def test_fixed_kn_outside_the_certified_interval_is_named():
    from robotfb.theorem.verdict import fixed_kn_reason

    g = _edge_gains(1.0)
    z = ([0.0, 0.0], [0.0, 0.0])
    rows, _, _, cert, verdict = decide(g, z, z, (1.0, 1.0), (5.0, 5.0), kn=100.0)
    lo, hi = kn_interval(1.0, 9.0, 50.0, 1.0, 5.0)
    assert cert == (lo, hi) and not lo < 100.0 <= hi and verdict == "fail"
    why = fixed_kn_reason(100.0, rows, cert, verdict)
    assert "--kn 100" in why and f"{hi:.6g}" in why
    inside = math.sqrt(lo * hi)
    rows, _, _, cert, verdict = decide(g, z, z, (1.0, 1.0), (5.0, 5.0), kn=inside)
    assert verdict == "pass" and fixed_kn_reason(inside, rows, cert, verdict) is None


def test_path_out_of_the_workspace_is_not_applicable():
    """A path reaching |xd| = 1.226 m > l1 + l2 = 1.2 m: NOT APPLICABLE naming the point (the
    radius at that time recomputed here), never a FAIL with a witness at a singular q."""
    s = build(RunConfig.model_validate({"trajectory": {"name": "paper", "amplitude": [0.9, 0.4]}}))
    c = check_gains(s, sensitivity=False)
    assert c.verdict == "not applicable" and c.exit_code == 3
    (why,) = c.reasons
    assert "leaves the workspace" in why and "l1 + l2 = 1.2 m" in why
    t = float(why.split("t = ")[1].split(" s")[0])
    r = float(np.hypot(*s.blocks.trajectory.derivatives(np.array([t]), 0)[0][:, 0]))
    assert r > s.blocks.plant.l1 + s.blocks.plant.l2
    assert f"{r:.4g} m" in why


def test_zero_sigma_floor_is_not_applicable(setup):
    c = check_gains(setup, sigma_floor=0.0, sensitivity=False)
    assert c.verdict == "not applicable"
    assert "Assumption 1" in c.reasons[0]
