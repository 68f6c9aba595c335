"""Certified enclosures: intervals against dense sampling, the closed forms against the
controller and plant code, branch-and-bound brackets against sampled values."""

import math
from fractions import Fraction

import numpy as np
import pytest

from robotfb.config import RunConfig
from robotfb.sim.build import build
from robotfb.theorem import certified as C
from robotfb.theorem import planar2_loop as P
from robotfb.theorem.bnb import branch_and_bound
from robotfb.theorem.check_region import plant2
from robotfb.theorem.interval import Dual, Interval, norm_2xk_upper, sqr, sqrt
from robotfb.theorem.sampled import loop_terms, state_from


@pytest.fixture(scope="module")
def setup():
    return build(RunConfig.model_validate({"gains": {"Kc": [10, 7]}}))


@pytest.fixture(scope="module")
def p(setup):
    return plant2(setup, 1.0)


def test_interval_ops_enclose_dense_samples():
    rng = np.random.default_rng(0)
    lo = rng.uniform(-4, 4, 200)
    hi = lo + rng.uniform(0, 3, 200)
    X = Interval(lo, hi)
    Y = Interval(lo + 5, hi + 6)  # positive: a safe divisor
    u = rng.uniform(size=(500, 1))
    x = lo + u * (hi - lo)
    y = lo + 5 + u[::-1] * (hi + 1 - lo)
    exprs = [
        (lambda a, b: a * b - a / b, lambda a, b: a * b - a / b),
        (lambda a, b: P.sin(a) * P.cos(b) + sqr(a), lambda a, b: np.sin(a) * np.cos(b) + a * a),
        (lambda a, b: sqrt(b) - 1.0 / b, lambda a, b: np.sqrt(b) - 1.0 / b),
    ]
    for fi, ff in exprs:
        enc = fi(X, Y)
        vals = ff(x, y)
        assert np.all(vals >= enc.lo) and np.all(vals <= enc.hi)


def test_trig_extrema_and_rounding_are_outward():
    s = P.sin(Interval(np.array([1.0]), np.array([2.0])))
    assert s.hi[0] == 1.0 and s.lo[0] < math.sin(1.0)
    c = P.cos(Interval(np.array([3.0]), np.array([3.3])))
    assert c.lo[0] == -1.0
    third = Interval(1.0) / Interval(3.0)
    assert third.lo[()] <= 1 / 3 <= third.hi[()] and third.lo[()] < third.hi[()]


def test_dual_gradient_encloses_finite_differences():
    f = lambda a, b: P.sin(a * b) / (2.0 + P.cos(a))
    X = Dual.variable(Interval(np.array([0.3]), np.array([0.5])), 0, 2)
    Y = Dual.variable(Interval(np.array([1.0]), np.array([1.2])), 1, 2)
    d = f(X, Y)
    h = 1e-6
    for a in np.linspace(0.3, 0.5, 5):
        for b in np.linspace(1.0, 1.2, 5):
            ga = (f(a + h, b) - f(a - h, b)) / (2 * h)
            gb = (f(a, b + h) - f(a, b - h)) / (2 * h)
            assert d.grad[0].lo[0] - 1e-8 <= ga <= d.grad[0].hi[0] + 1e-8
            assert d.grad[1].lo[0] - 1e-8 <= gb <= d.grad[1].hi[0] + 1e-8


def test_closed_forms_match_the_controller_and_plant(setup, p):
    """Omega2 = B qt' and Nb = c0 + L v - M^-1 Vm(r) r, against loop_terms at random states."""
    rng = np.random.default_rng(1)
    for _ in range(5):
        t = rng.uniform(0, 60)
        q = rng.uniform(-2, 2, 2)
        if math.sin(q[1]) < 0.2:
            q[1] = 1.0
        r, qt, s = rng.normal(size=(3, 2))
        st = state_from(setup, t, q, r, qt, s)
        N, om = loop_terms(setup, st)
        tr = P.trig_q(q[0], q[1])
        lp = P.loop_at(p, t, tr)
        np.testing.assert_allclose(P.mv(lp.B, s - p.alpha * qt), om, rtol=1e-10, atol=1e-12)
        lin = [P.mv(lp.Lr, r), P.mv(lp.Lqt, qt), P.mv(lp.Ls, s)]
        quad = P.nb_quadratic(p, tr, lp.Minv, r)
        Nm = [lp.N0[i] + sum(x[i] for x in lin) - quad[i] for i in range(2)]
        np.testing.assert_allclose(Nm, N, rtol=1e-10, atol=1e-10)


def test_path_closed_form_matches_ik_and_differential_kinematics(setup, p):
    from robotfb.theorem.desired import joint_derivatives

    for t in (0.0, 7.3, 41.0):
        xd = setup.blocks.trajectory.derivatives(t, 3)
        qd = setup.blocks.model.inverse_kinematics(xd[0], setup.initial.q0)
        want = joint_derivatives(setup.blocks.model, qd, xd[1], xd[2], xd[3])
        pa = P.path_at(p, P.xd_derivs(p, t, 3))
        for got, ref in zip((pa.qd1, pa.qd2, pa.qd3), want, strict=True):
            np.testing.assert_allclose(got, ref, rtol=1e-6, atol=1e-12)
        np.testing.assert_allclose([pa.tr.c2, pa.tr.s2], [math.cos(qd[1]), math.sin(qd[1])])


def test_box_enclosures_contain_sampled_values(p):
    """B, N0 over (t, q) boxes contain the values at dense points of the boxes."""
    rng = np.random.default_rng(2)
    lo = np.array([[3.0, -1.0, 0.8], [20.0, 2.0, 2.0]])
    hi = lo + np.array([[0.5, 0.05, 0.05], [2.0, 0.2, 0.1]])
    T, Q1, Q2 = (Interval(lo[:, k], hi[:, k]) for k in range(3))
    enc = P.loop_at(p, T, P.trig_q(Q1, Q2))
    for b in range(2):
        u = rng.uniform(size=(400, 3))
        x = lo[b] + u * (hi[b] - lo[b])
        pt = P.loop_at(p, x[:, 0], P.trig_q(x[:, 1], x[:, 2]))
        for i in range(2):
            for j in range(2):
                assert np.all(pt.B[i][j] >= enc.B[i][j].lo[b])
                assert np.all(pt.B[i][j] <= enc.B[i][j].hi[b])
            assert np.all(pt.N0[i] >= enc.N0[i].lo[b]) and np.all(pt.N0[i] <= enc.N0[i].hi[b])


def test_cancelled_l_blocks_equal_and_enclose_tighter(p):
    """L with M^{-1} M cancelled (loop_at(..., cancel=True)) equals the plain form at random
    points, and over boxes encloses the dense samples with a narrower enclosure."""
    rng = np.random.default_rng(12)
    t, psi, q2 = rng.uniform(0, 60, 50), rng.uniform(-3, 3, 50), rng.uniform(0.3, 2.9, 50)
    tr = P.trig_q2(q2)
    xr = P.xd_rotated(p, t, psi, 2)
    a, b = P.loop_at(p, t, tr, xr), P.loop_at(p, t, tr, xr, cancel=True)
    for name in ("Lr", "Lqt", "Ls"):
        np.testing.assert_allclose(np.array(getattr(b, name)), np.array(getattr(a, name)), 1e-11)
    lo = np.array([[3.0, -1.0, 0.45], [20.0, 2.0, 2.0]])
    hi = lo + np.array([[0.5, 0.1, 0.02], [2.0, 0.2, 0.1]])
    T, PSI, Q2 = (Interval(lo[:, k], hi[:, k]) for k in range(3))
    trb, xb = P.trig_q2(Q2), P.xd_rotated(p, T, PSI, 2)
    plain, canc = P.loop_at(p, T, trb, xb), P.loop_at(p, T, trb, xb, cancel=True)
    u = rng.uniform(size=(800, 3))
    for k in range(2):
        x = lo[k] + u * (hi[k] - lo[k])
        pt = P.loop_at(p, x[:, 0], P.trig_q2(x[:, 2]), P.xd_rotated(p, x[:, 0], x[:, 1], 2))
        wp = wc = 0.0
        for name in ("Lr", "Lqt", "Ls"):
            for i in range(2):
                for j in range(2):
                    enc, val = getattr(canc, name)[i][j], getattr(pt, name)[i][j]
                    assert np.all(val >= enc.lo[k]) and np.all(val <= enc.hi[k])
                    wc += enc.width[k]
                    wp += getattr(plain, name)[i][j].width[k]
        assert wc < 0.7 * wp


def test_lambda_min_mass_exact_value(p):
    lo, hi, q2 = C.lambda_min_mass(p)
    p1, p2, p3 = p.p1, p.p2, p.p3
    m11, m12 = p2 + p3 + 2 * p1, p2 + p1  # q2 = 0
    exact = 0.5 * (m11 + p2) - math.sqrt(0.25 * (m11 - p2) ** 2 + m12**2)
    assert q2 == 0.0 and lo <= exact <= hi and hi - exact < 1e-12
    assert exact == pytest.approx(0.1127544, abs=1e-7)


def test_norm_bound_is_an_upper_bound():
    rng = np.random.default_rng(3)
    A = rng.normal(size=(2, 5))
    ub = norm_2xk_upper(([Interval(x) for x in A[0]], [Interval(x) for x in A[1]]))
    assert ub[()] >= np.linalg.norm(A, 2) >= ub[()] * (1 - 1e-12)


def test_branch_and_bound_brackets_a_known_maximum():
    """sup of sin(x) cos(y) over [0, 3]^2 is 1 at (pi/2, 0)."""

    def fn(lo, hi):
        X, Y = Interval(lo[:, 0], hi[:, 0]), Interval(lo[:, 1], hi[:, 1])
        c = 0.5 * (lo + hi)
        return (P.sin(X) * P.cos(Y)).hi, np.sin(c[:, 0]) * np.cos(c[:, 1]), c

    res = branch_and_bound(
        fn, np.array([[0.0, 0.0]]), np.array([[3.0, 3.0]]), np.ones(2), tol=1e-4, max_boxes=20000
    )
    assert res.lower <= 1.0 <= res.upper and res.upper - res.lower < 2e-4


def test_rho_c_bracket_contains_sampled_ratios(p):
    """Small region budget: the upper end bounds every sampled ratio, the witness is admissible."""
    period = C.common_period(p.omega)
    floor = 0.2
    reg = C.Region(p, period, floor, (1.0, 1.0 + 1e-12), C.q2_domain(p, floor), C.kappa_bound())
    res, cert, state = C.bracket_rho(reg, "c", tol=1e-2, max_boxes=20000)
    assert 0 < cert <= res.upper
    rng = np.random.default_rng(4)
    t = rng.uniform(0, period, 3000)
    q1 = rng.uniform(-math.pi, math.pi, 3000)
    q2 = rng.uniform(*reg.q2_domain, 3000)
    tr = P.trig_q(q1, q2)
    lp = P.loop_at(p, t, tr)
    ok = P.sigma_min_J(p, tr.c2) >= floor
    e2 = lp.e[0] ** 2 + lp.e[1] ** 2
    ok &= e2 < 1.0
    B = np.stack([np.stack(lp.B[0], -1), np.stack(lp.B[1], -1)], 1)
    vals = (
        math.sqrt(1 + p.alpha**2)
        * np.linalg.norm(B, 2, axis=(1, 2))
        * np.sqrt(np.maximum(1 - e2, 0.0))
    )
    assert vals[ok].max() <= res.upper
    assert state is not None and np.hypot(*state["qt"]) > 0


def test_rho_o_bracket_contains_sampled_ratios(p):
    """Small budget: the upper end bounds |Nb| / ||z|| at random admissible states (the joint
    angles in the original frame, not the rotated one of the boxes), the lower end is below
    it (the large ball is in test_rho_o_box_bound_contains_sampled_ratios)."""
    R = 1.0
    period = C.common_period(p.omega)
    floor = 0.2
    reg = C.Region(
        p, period, floor, (R * R, R * R * (1 + 1e-12)), C.q2_domain(p, floor), C.kappa_bound()
    )
    res, cert, _ = C.bracket_rho(reg, "o", tol=2e-2, max_boxes=40000)
    assert 0 < cert <= res.upper
    rng = np.random.default_rng(9)
    m = 6000
    t = rng.uniform(0, period, m)
    q1, q2 = rng.uniform(-math.pi, math.pi, m), rng.uniform(*reg.q2_domain, m)
    tr = P.trig_q(q1, q2)
    lp = P.loop_at(p, t, tr)
    pa = P.path_at(p, P.xd_derivs(p, t, 3))
    c0 = P.vsub(lp.N0, pa.qd2)
    e2 = lp.e[0] ** 2 + lp.e[1] ** 2
    ok = (P.sigma_min_J(p, tr.c2) >= floor) & (e2 < R * R)
    v = rng.normal(size=(m, 6))
    v *= (
        np.sqrt(np.maximum(R * R - e2, 0)) * rng.uniform(size=m) ** 2 / np.linalg.norm(v, axis=1)
    )[:, None]
    ratio = np.linalg.norm(C._nb_float(p, lp, tr, c0, v), axis=1) / np.sqrt(e2 + (v**2).sum(1))
    assert ok.sum() > 1000 and ratio[ok].max() <= res.upper
    assert ratio[ok].max() > 0.3 * res.upper


def test_common_period():
    assert C.common_period((0.1, 0.2)) == pytest.approx(2 * math.pi / 0.1)
    assert C.common_period((0.5, 0.75)) == pytest.approx(2 * math.pi / 0.25)
    assert C.common_period((1.0, math.sqrt(2))) is None
    # exact: the floats 0.1 and 0.3 (or 0.3 and 0.2) are not exactly 1:3 (3:2), so refused
    assert Fraction(0.3) / Fraction(0.1) != 3 and C.common_period((0.1, 0.3)) is None
    assert C.common_period((0.3, 0.2)) is None


def test_constants_are_enclosed():
    """Products of float constants in a certified evaluation enclose the exact product of the
    floats (l1*l2, p1*p1, omega**k are not representable: rounded to nearest they would not)."""
    iv = Interval(np.array([0.0]))
    for f, exact in (
        (P.cmul(iv, 0.6, 0.6), Fraction(0.6) ** 2),
        (P.cmul(iv, 0.36, 0.36), Fraction(0.36) ** 2),
        (P.cpow(iv, 0.1, 3), Fraction(0.1) ** 3),
        (P.cadd(iv, 0.43, 0.93), Fraction(0.43) + Fraction(0.93)),
    ):
        assert Fraction(f.lo[()]) <= exact <= Fraction(f.hi[()]) and f.lo[()] < f.hi[()]
    assert P.cmul(np.array([0.0]), 0.6, 0.6) == 0.6 * 0.6  # float evaluations are unchanged


def test_rotated_frame_equals_the_loop(p):
    """The loop at (t, q1, q2) equals the loop at (0, q2) with xd rotated: psi = angle(xd) - q1."""
    rng = np.random.default_rng(5)
    t = rng.uniform(0, 60, 20)
    q1, q2 = rng.uniform(-3, 3, 20), rng.uniform(0.3, 2.9, 20)
    a = P.loop_at(p, t, P.trig_q(q1, q2))
    x = P.xd_derivs(p, t, 0)[0]
    psi = np.arctan2(x[1], x[0]) - q1
    b = P.loop_at(p, t, P.trig_q2(q2), P.xd_rotated(p, t, psi, 2))
    for name in ("B", "N0", "Lr", "Lqt", "Ls"):
        np.testing.assert_allclose(np.array(getattr(b, name)), np.array(getattr(a, name)), 1e-10)
    np.testing.assert_allclose(np.hypot(*b.e), np.hypot(*a.e), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(C.to_q1(p, t, psi), q1)


def _ratios(p, pts, v):
    """``||Nb|| / ||z||`` at points ``(t, psi, q2)`` and ``v = (r, qt, s)`` (float forms)."""
    tr = P.trig_q2(pts[:, 2])
    lp = P.loop_at(p, pts[:, 0], tr, P.xd_rotated(p, pts[:, 0], pts[:, 1], 2))
    pa = P.path_at(p, P.xd_derivs(p, pts[:, 0], 3))
    c0 = P.vsub(lp.N0, pa.qd2)
    e2 = lp.e[0] ** 2 + lp.e[1] ** 2
    nb = C._nb_float(p, lp, tr, c0, v)
    return np.linalg.norm(nb, axis=1) / np.sqrt(e2 + (v**2).sum(1)), e2


@pytest.mark.parametrize(
    ("on_path", "R", "dq2"),
    [
        (True, 1.5, 0.0),
        (False, 1.5, 0.0),
        (False, 60.0, 0.0),
        (True, 60.0, 0.0),
        (False, 60.0, -1.0),
    ],
)
def test_rho_o_box_bound_contains_sampled_ratios(p, on_path, R, dq2):
    """A box of (t, psi, q2) on the desired path (mean-value form) or off it (c0/|e|), in a
    small ball or a large one (the quadratic term matters; the radial bound), and near the
    sigma floor: the bound exceeds |Nb|/||z|| at random states of the box (random r, qt, s in
    the ball, along every ||z||) and at the best states a local search finds from them."""
    period = C.common_period(p.omega)
    floor = 0.2
    reg = C.Region(p, period, floor, (R * R, R * R), C.q2_domain(p, floor), C.kappa_bound())
    t0 = 12.0
    x = P.xd_derivs(p, np.array([t0]), 0)[0]
    trp = P.trig_path(p, x)
    psid = float(np.arctan2(x[1], x[0])[0] - np.arctan2(trp.s1, trp.c1)[0])
    q2d = float(np.arctan2(trp.s2, trp.c2)[0])
    c = np.array([t0, psid, q2d]) + (0.0 if on_path else np.array([0.0, 0.2, -0.15]))
    if dq2:
        c[2] = reg.q2_domain[0] + 0.02  # near the floor, where c0 / |e| is largest
    w = np.array([0.2, 0.01, 0.01])
    ub = C.rho_o_objective(reg)((c - w)[None], (c + w)[None])[0][0]
    assert np.isfinite(ub)
    rng = np.random.default_rng(6)
    m = 4000
    pts = c - w + rng.uniform(size=(m, 3)) * 2 * w
    e2 = _ratios(p, pts, np.zeros((m, 6)))[1]
    v = rng.normal(size=(m, 6))
    v *= (
        np.sqrt(np.maximum(R * R - e2, 0)) * rng.uniform(size=m) ** 3 / np.linalg.norm(v, axis=1)
    )[:, None]
    ratio = _ratios(p, pts, v)[0]
    assert ratio.max() <= ub
    assert ratio.max() > 0.3 * ub  # the bound is not vacuous

    # a vectorised local search from the best states: the box coordinates and v perturbed
    # with shrinking steps (v kept in the ball), the best 40 kept each round
    keep = np.argsort(-ratio)[:40]
    bp, bv, br = pts[keep], v[keep], ratio[keep]
    for step in np.geomspace(0.3, 1e-3, 12):
        cp = np.clip(np.repeat(bp, 25, 0) + rng.normal(size=(1000, 3)) * w * step, c - w, c + w)
        cv = np.repeat(bv, 25, 0) + rng.normal(size=(1000, 6)) * step * max(R, 1.0) * 0.3
        room = np.sqrt(np.maximum(R * R - _ratios(p, cp, np.zeros((1000, 6)))[1], 0.0))
        nv = np.linalg.norm(cv, axis=1)
        cv *= np.minimum(1.0, room / np.maximum(nv, 1e-300))[:, None]
        cr = _ratios(p, cp, cv)[0]
        allp, allv = np.vstack([bp, cp]), np.vstack([bv, cv])
        allr = np.concatenate([br, cr])
        top = np.argsort(-allr)[:40]
        bp, bv, br = allp[top], allv[top], allr[top]
    assert br.max() <= ub
    assert br.max() >= ratio.max()


@pytest.mark.parametrize("name", ["paper", "circle", "lissajous"])
def test_trajectories_as_sinusoids(name):
    """paper, circle and lissajous are one sinusoid per axis: the closed form used by the
    enclosures equals the trajectory's own derivatives, and its interval form encloses them."""
    s = build(RunConfig.model_validate({"trajectory": {"name": name}}))
    p = plant2(s, 1.0)
    t = np.linspace(0.0, 30.0, 301)
    want = s.blocks.trajectory.derivatives(t, 3)
    got = P.xd_derivs(p, t, 3)
    enc = P.xd_derivs(p, Interval(t - 1e-3, t + 1e-3), 3)
    for k in range(4):
        np.testing.assert_allclose(np.array(got[k]), want[k], rtol=1e-12, atol=1e-14)
        for i in range(2):
            assert np.all(enc[k][i].lo <= want[k][i]) and np.all(want[k][i] <= enc[k][i].hi)


def test_circle_on_planar2_is_certified():
    from robotfb.theorem.conditions import check_gains

    s = build(RunConfig.model_validate({"trajectory": {"name": "circle"}}))
    c = check_gains(s, effort=0.05, sensitivity=False)
    assert c.method == "certified" and c.region["period_s"] == pytest.approx(10.0)
    assert c.verdict == "fail" and c.bounds["rho_c"].lo > 0


def test_interval_inf_minus_inf_is_the_whole_line_without_a_warning():
    import warnings

    from robotfb.theorem.interval import Interval

    a, b = Interval(-np.inf, 1.0), Interval(1.0, np.inf)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # numpy's "invalid value" would be an error here
        for r in (a + b, a - a, b - b):
            assert r.lo == -np.inf and r.hi == np.inf
