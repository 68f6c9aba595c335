"""Certified brackets of Theorem 1's bounds for the planar arm on a trajectory that is one
sinusoid per axis (paper, circle, lissajous).

Everything is an enclosure by :mod:`robotfb.theorem.interval` (outward rounding) of the
closed forms of :mod:`robotfb.theorem.planar2_loop`, refined by
:func:`robotfb.theorem.bnb.branch_and_bound` over boxes of ``(t, psi, q2)`` with
``psi = angle(xd(t)) - q1`` (the loop evaluated in the frame of link 1,
:func:`~robotfb.theorem.planar2_loop.xd_rotated`):

* the time boxes cover one period of ``xd`` (the common period of its sinusoids), so the
  bounds hold for every ``t >= 0``;
* the region is ``||z|| <= R`` (53)-(54) with ``q`` on the elbow branch of ``qd`` and
  ``sigma_min(J(q)) >= sigma_floor`` (Assumption 1); q1 ranges over one turn (all terms are
  2 pi periodic in q1);
* ``rho_c = sqrt(1 + alpha^2) sup sigma_max(B(t, q)) sqrt(1 - |e|^2 / R^2)`` (from
  ``Omega2 = B qt'``, ``qt' = s - alpha qt``: a 3-D problem);
* ``rho_o``: for fixed ``(t, q)``, ``Nb = c0 + L v - M^{-1} Vm(q, r) r`` with ``c0 = C e``;
  ``C`` is enclosed either by ``c0 / |e|`` (boxes away from the path) or by the mean-value
  form ``C = dg/dx(H) Je(H)^{-1} + K`` in ``x = (psi, q2)`` over the hull ``H`` of the box and
  of the path's ``x`` (boxes on the path, where ``c0 / |e|`` is 0/0); the linear part is
  bounded by ``||[C | L]|| ||z||`` and by ``|c0| + ||L|| |v|``, the quadratic one by
  ``k |v|^2``, ``k = ||M^{-1}|| p1 |sin q2| kappa``, ``kappa = max_{|r|=1} |Vm(q,r) r| /
  (p1 |sin q2|)``, both at the same ``||z||`` (:mod:`robotfb.theorem.radial`; adding their
  two suprema, ``||[C | L]|| + k sqrt(R^2 - |e|^2)``, is the cruder bound also kept); L is
  enclosed with ``M^{-1} M`` cancelled (``loop_at(..., cancel=True)``);
* lower bounds are values at admissible states (witnesses), re-evaluated in interval
  arithmetic, so they are certified too.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from robotfb.robots.base import Array
from robotfb.theorem import planar2_loop as P
from robotfb.theorem.bnb import BBResult, branch_and_bound
from robotfb.theorem.interval import (
    Dual,
    Interval,
    norm_2xk,
    norm_2xk_upper,
    sqr,
    sqrt,
)
from robotfb.theorem.radial import radial_bound

Progress = Callable[[int, int], None]

#: weight of q2 against psi (rad) and omega_max t when choosing the side to bisect
SPLIT_Q2 = 30.0


def common_period(omega: tuple[float, ...], max_den: int = 64) -> float | None:
    """Common period ``2 pi / w`` of sinusoids with angular frequencies ``omega`` (or None).

    Commensurability is decided exactly: the ratio of each float frequency to the first, as a
    rational number (floats are exact dyadic rationals), must have a denominator of at most
    ``max_den``. So (0.1, 0.2) has a common period (0.2 is exactly twice 0.1 in binary) and
    (0.1, 0.3) has none (their floats are not exactly 1:3)."""
    ws = [abs(w) for w in omega if w != 0.0]
    if not ws:
        return 0.0
    base = ws[0]
    fr = []
    for w in ws:
        f = Fraction(w) / Fraction(base)
        if f.denominator > max_den:
            return None
        fr.append(f)
    den = math.lcm(*(f.denominator for f in fr))
    num = math.gcd(*(int(f * den) for f in fr))
    return 2 * math.pi * den / (base * num)


def _pt(x: float) -> Interval:
    return Interval(np.array([float(x)]))


def norm_iv(v: tuple) -> Interval:
    """Euclidean norm of a vector of intervals."""
    return sqrt(sum((sqr(x) for x in v[1:]), start=sqr(v[0])))


@dataclass
class Region:
    """The region of the check and the constants the bounds need."""

    p: P.Plant2
    period: float
    floor: float
    R2: tuple[float, float]  # bracket of R^2
    q2_domain: tuple[float, float]
    kappa: float


def lambda_min_mass(p: P.Plant2, boxes: int = 4096) -> tuple[float, float, float]:
    """Bracket of ``min_q lambda_min(M(q))`` and the ``q2`` that attains the upper end."""
    edges = np.linspace(-math.pi, math.pi, boxes + 1)
    lam = P.mass_eig_min(p, P.cos(Interval(edges[:-1], edges[1:])))
    pts = np.concatenate([edges, [0.0]])
    vals = P.mass_eig_min(p, np.cos(pts))
    k = int(np.argmin(vals))
    hi = float(P.mass_eig_min(p, P.cos(_pt(pts[k]))).hi[0])
    return float(lam.lo.min()), hi, float(pts[k])


def kappa_bound(boxes: int = 4096) -> float:
    """``max_{|r| = 1} sqrt((2 r1 r2 + r2^2)^2 + r1^4)`` (certified upper bound)."""
    edges = np.linspace(0.0, math.pi, boxes + 1)
    ph = Interval(edges[:-1], edges[1:])
    c, s = P.cos(ph), P.sin(ph)
    val = sqrt(sqr(2.0 * c * s + sqr(s)) + sqr(sqr(c)))
    return float(val.hi.max())


def path_bounds(p: P.Plant2, period: float, boxes: int = 16384) -> dict[str, object]:
    """Brackets of ``zeta_N1 = sup |qd''|``, ``zeta_N2 = sup |qd'''|`` and ``min sigma(J(qd))``."""
    edges = np.linspace(0.0, period, boxes + 1)
    edges[-1] = period * (1 + 1e-9)  # a little over one period (float rounding of 2 pi / w)
    T = Interval(edges[:-1], edges[1:])
    pa = P.path_at(p, P.xd_derivs(p, T, 3))
    mids = 0.5 * (edges[:-1] + edges[1:])
    pm = P.path_at(p, P.xd_derivs(p, Interval(mids), 3))
    out: dict[str, object] = {}
    for name, enc, pt in (("zeta_N1", pa.qd2, pm.qd2), ("zeta_N2", pa.qd3, pm.qd3)):
        up = [float(x.mag().max()) for x in enc]
        low = [float(x.mig().max()) for x in pt]
        out[name] = (low, up)
    sig = P.sigma_min_J(p, pa.tr.c2)
    sig_pt = P.sigma_min_J(p, pm.tr.c2)
    out["sigma_path"] = (float(sig.lo.min()), float(sig_pt.hi.min()))
    return out


def q2_domain(p: P.Plant2, floor: float, boxes: int = 8192) -> tuple[float, float] | None:
    """Hull of the q2 on the branch where ``sigma_min(J) >= floor`` may hold (a superset)."""
    edges = np.linspace(0.0, math.pi, boxes + 1) * p.branch
    a, b = np.minimum(edges[:-1], edges[1:]), np.maximum(edges[:-1], edges[1:])
    sig = P.sigma_min_J(p, P.cos(Interval(a, b)))
    keep = sig.hi >= floor
    if not keep.any():
        return None
    return float(a[keep].min()), float(b[keep].max())


# -- the two suprema --------------------------------------------------------------------------


def _boxes(reg: Region, nt: int, n1: int, n2: int) -> tuple[Array, Array]:
    """Initial boxes of ``(t, psi, q2)``, ``psi = angle(xd(t)) - q1`` over one turn."""
    pi = math.pi * (1 + 1e-12)
    t = np.linspace(0.0, reg.period * (1 + 1e-9), nt + 1)  # a little over one period
    q1 = np.linspace(-pi, pi, n1 + 1)
    q2 = np.linspace(*reg.q2_domain, n2 + 1)
    g = np.stack(np.meshgrid(np.arange(nt), np.arange(n1), np.arange(n2), indexing="ij"), -1)
    g = g.reshape(-1, 3)
    lo = np.stack([t[g[:, 0]], q1[g[:, 1]], q2[g[:, 2]]], 1)
    hi = np.stack([t[g[:, 0] + 1], q1[g[:, 1] + 1], q2[g[:, 2] + 1]], 1)
    return lo, hi


def to_q1(p: P.Plant2, t: Array, psi: Array) -> Array:
    """``q1 = angle(xd(t)) - psi``."""
    x = P.xd_derivs(p, np.asarray(t, float), 0)[0]
    return np.arctan2(x[1], x[0]) - psi


def _centre_ok(reg: Region, trc: P.Trig, e2c: Array) -> Array:
    sig = P.sigma_min_J(reg.p, trc.c2)
    return (
        (e2c < reg.R2[0] * (1 - 1e-9))
        & (sig >= reg.floor * (1 + 1e-9))
        & (reg.p.branch * trc.s2 > 0)
    )


def _outside(reg: Region, tr: P.Trig, e2: Interval) -> Array:
    return (e2.lo > reg.R2[1]) | (P.sigma_min_J(reg.p, tr.c2).hi < reg.floor)


def _split(lo: Array, hi: Array) -> tuple[Interval, Interval, Interval]:
    return tuple(Interval(lo[:, k], hi[:, k]) for k in range(3))  # type: ignore[return-value]


def rho_c_objective(reg: Region) -> Callable[[Array, Array], tuple[Array, Array, Array]]:
    """Objective of the rho_c branch-and-bound over ``(t, psi, q2)`` boxes."""
    p = reg.p
    sa = sqrt(Interval(1.0) + p.alpha * p.alpha)
    R2 = Interval(reg.R2[1])

    def fn(lo: Array, hi: Array) -> tuple[Array, Array, Array]:
        T, PSI, Q2 = _split(lo, hi)
        tr = P.trig_q2(Q2)
        lp = P.loop_at(p, T, tr, P.xd_rotated(p, T, PSI, 2))
        e2 = sqr(lp.e[0]) + sqr(lp.e[1])
        ub = (sa * norm_2xk((list(lp.B[0]), list(lp.B[1]))) * sqrt(1.0 - e2 / R2)).hi
        ub = np.where(_outside(reg, tr, e2), -math.inf, ub)
        val, wit = _rho_c_centres(reg, 0.5 * (lo + hi))
        return ub, val, wit

    return fn


def _rho_c_centres(reg: Region, c: Array) -> tuple[Array, Array]:
    p = reg.p
    trc = P.trig_q2(c[:, 2])
    lc = P.loop_at(p, c[:, 0], trc, P.xd_rotated(p, c[:, 0], c[:, 1], 2))
    Bc = np.stack([np.stack(lc.B[0], -1), np.stack(lc.B[1], -1)], 1)
    e2c = lc.e[0] ** 2 + lc.e[1] ** 2
    val = math.sqrt(1 + p.alpha**2) * np.linalg.norm(Bc, 2, axis=(1, 2))
    val = val * np.sqrt(np.maximum(1 - e2c / reg.R2[0], 0.0))
    return np.where(_centre_ok(reg, trc, e2c), val, -math.inf), c


def _refine(reg: Region, which: str, starts: list[Array], evals: int) -> Array | None:
    """Local (Nelder-Mead) maximisation of the admissible value from the best points."""
    from scipy.optimize import minimize

    centres = _rho_c_centres if which == "c" else _rho_o_centres
    best, best_w = -math.inf, None
    uniq = {tuple(np.round(s[:3], 9)): s[:3] for s in starts[::-1]}
    for x0 in list(uniq.values())[:4]:

        def neg(x: Array) -> float:
            v = centres(reg, np.asarray(x, float)[None])[0][0]
            return -v if np.isfinite(v) else 1e300

        res = minimize(neg, x0, method="Nelder-Mead", options={"maxfev": evals, "xatol": 1e-10})
        val, wit = centres(reg, np.asarray(res.x, float)[None])
        if val[0] > best:
            best, best_w = float(val[0]), wit[0]
    return best_w


def _rows(lp: P.Loop, i: int) -> list:
    return [lp.Lr[i][0], lp.Lr[i][1], lp.Lqt[i][0], lp.Lqt[i][1], lp.Ls[i][0], lp.Ls[i][1]]


def rho_o_objective(reg: Region) -> Callable[[Array, Array], tuple[Array, Array, Array]]:
    """Objective of the rho_o branch-and-bound; witnesses are ``(t, psi, q2, r, qt, s)``."""
    p = reg.p
    quad_k = Interval(p.p1) * Interval(reg.kappa)
    R2 = Interval(reg.R2[1])

    def fn(lo: Array, hi: Array) -> tuple[Array, Array, Array]:
        T, PSI, Q2 = _split(lo, hi)
        tr = P.trig_q2(Q2)
        xr = P.xd_rotated(p, T, PSI, 2)
        lp = P.loop_at(p, T, tr, xr, cancel=True)
        pa = P.path_at(p, P.xd_derivs(p, T, 3))
        c0 = P.vsub(lp.N0, pa.qd2)
        e2 = sqr(lp.e[0]) + sqr(lp.e[1])
        r0, r1 = _rows(lp, 0), _rows(lp, 1)
        en = sqrt(e2)
        naive = norm_2xk_upper(([c0[0] / en, *r0], [c0[1] / en, *r1]))
        # mean-value form in (psi, q2) on the hull H of the box and of the path's (psi, q2)
        # over T: g(psi, q2) - g(path) = G (d psi, d q2), e = Je (d psi, d q2) with G, Je
        # enclosed over H, so c0 = (G Je^{-1} + K) e
        tc = T.mid
        xc = P.xd_derivs(p, tc, 0)[0]
        trp = P.trig_path(p, xc)
        psid = np.arctan2(xc[1], xc[0]) - np.arctan2(trp.s1, trp.c1)  # angle(xd) - qd1
        psid = psid + 2 * math.pi * np.round((PSI.mid - psid) / (2 * math.pi))
        q2d = np.arctan2(trp.s2, trp.c2)
        x0, x1 = P.xd_derivs(p, T, 1)
        theta_dot = (x0[0] * x1[1] - x0[1] * x1[0]) / (sqr(x0[0]) + sqr(x0[1]))
        halfw = 0.5 * T.width
        radp = halfw * (theta_dot - pa.qd1[0]).mag() * (1 + 1e-12) + 1e-9
        rad2 = halfw * pa.qd1[1].mag() * (1 + 1e-12) + 1e-9
        Hp = Interval(np.minimum(PSI.lo, psid - radp), np.maximum(PSI.hi, psid + radp))
        H2 = Interval(np.minimum(Q2.lo, q2d - rad2), np.maximum(Q2.hi, q2d + rad2))
        dp, d2 = Dual.variable(Hp, 0, 2), Dual.variable(H2, 1, 2)
        gd = P.g_term(p, T, P.trig_q2(d2), P.xd_rotated(p, T, dp, 2))
        G = ((gd[0].grad[0], gd[0].grad[1]), (gd[1].grad[0], gd[1].grad[1]))
        nx = sqrt(sqr(x0[0]) + sqr(x0[1]))
        cp, sp, c2, s2 = P.cos(Hp), P.sin(Hp), P.cos(H2), P.sin(H2)
        # e = (|xd| cos psi, |xd| sin psi) - f(0, q2): its Jacobian Je in (psi, q2) over H;
        # the mean of Je on the segment has each entry in that entry's range, so its inverse
        # is enclosed by the 2 x 2 inverse formula on the entry intervals
        E = ((-(nx * sp), p.l2 * s2), (nx * cp, -(p.l2 * c2)))
        det = E[0][0] * E[1][1] - E[0][1] * E[1][0]
        Je_inv = ((E[1][1] / det, -E[0][1] / det), (-E[1][0] / det, E[0][0] / det))
        C = P.madd(P.mm(G, Je_inv), P.k_matrix(p, tr))
        mvf = norm_2xk_upper(([C[0][0], C[0][1], *r0], [C[1][0], C[1][1], *r1]))
        lam = P.mass_eig_min(p, tr.c2)
        lam = Interval(np.where(lam.lo > 0, lam.lo, 0.0))
        rest = sqrt(R2 - Interval(e2.lo))
        kq = quad_k * Interval(np.maximum((p.branch * tr.s2).hi, 0.0)) / lam
        na = np.minimum(naive, mvf)
        ub = (Interval(na) + kq * rest).hi  # the two suprema added (the bound before radial)
        # the linear and quadratic parts at the same ||z|| (robotfb.theorem.radial)
        b = norm_2xk_upper((r0, r1))
        a = np.minimum(norm_iv(c0).hi, (Interval(norm_2xk_upper(C)) * sqrt(Interval(e2.hi))).hi)
        ub = np.minimum(ub, radial_bound(na, a, b, kq.hi, en.lo, rest.hi))
        ub = np.where(_outside(reg, tr, e2), -math.inf, ub)
        val, wit = _rho_o_centres(reg, 0.5 * (lo + hi))
        return ub, val, wit

    return fn


def _nb_float(p: P.Plant2, lp: P.Loop, tr: P.Trig, c0: tuple, v: Array) -> Array:
    r, qt, s = (v[:, 0], v[:, 1]), (v[:, 2], v[:, 3]), (v[:, 4], v[:, 5])
    lin = [P.mv(lp.Lr, r), P.mv(lp.Lqt, qt), P.mv(lp.Ls, s)]
    quad = P.nb_quadratic(p, tr, lp.Minv, r)
    return np.stack([c0[i] + sum(x[i] for x in lin) - quad[i] for i in range(2)], -1)


def _rho_o_centres(reg: Region, c: Array) -> tuple[Array, Array]:
    p = reg.p
    trc = P.trig_q2(c[:, 2])
    lc = P.loop_at(p, c[:, 0], trc, P.xd_rotated(p, c[:, 0], c[:, 1], 2))
    pc = P.path_at(p, P.xd_derivs(p, c[:, 0], 3))
    c0 = P.vsub(lc.N0, pc.qd2)
    e2 = lc.e[0] ** 2 + lc.e[1] ** 2
    en = np.sqrt(e2)
    safe = np.where(en > 0, en, 1.0)
    A = np.stack([np.stack([c0[i] / safe, *_rows(lc, i)], -1) for i in range(2)], 1)  # (m, 2, 7)
    A = np.where(np.isfinite(A), A, 0.0)
    x = np.linalg.svd(A)[2][:, 0, :]
    x = np.where(x[:, :1] < 0, -x, x)
    x0 = np.maximum(x[:, 0], 1e-12)
    v = x[:, 1:] * (en / x0)[:, None]
    room = np.maximum(reg.R2[0] * (1 - 1e-9) - e2, 0.0)
    nv2 = (v**2).sum(1)
    shrink = np.where(nv2 > room, np.sqrt(room / np.maximum(nv2, 1e-300)), 1.0)
    best_v, best = v * shrink[:, None], None
    for k in (shrink, np.sqrt(room / np.maximum(nv2, 1e-300))):
        vk = v * k[:, None]
        ratio = np.linalg.norm(_nb_float(p, lc, trc, c0, vk), axis=1) / np.sqrt(e2 + (vk**2).sum(1))
        if best is None:
            best = ratio
            best_v = vk
        else:
            better = ratio > best
            best = np.where(better, ratio, best)
            best_v = np.where(better[:, None], vk, best_v)
    ok = _centre_ok(reg, trc, e2) & (en > 0) & np.isfinite(best)
    return np.where(ok, best, -math.inf), np.concatenate([c, best_v], 1)


# -- certified values at witnesses --------------------------------------------------------------


def witness_rho_c(reg: Region, w: Array) -> tuple[float, dict[str, list[float]]]:
    """Certified lower bound of rho_c from the state built at ``w = (t, psi, q2)``."""
    p, a = reg.p, reg.p.alpha
    t, psi, q2 = (float(x) for x in w)
    q1 = float(to_q1(p, np.array(t), psi))
    lc = P.loop_at(p, np.array([t]), P.trig_q(np.array([q1]), np.array([q2])))
    Bc = np.array([[lc.B[0][0][0], lc.B[0][1][0]], [lc.B[1][0][0], lc.B[1][1][0]]])
    u = np.linalg.svd(Bc)[2][0]
    e2 = float(lc.e[0][0] ** 2 + lc.e[1][0] ** 2)
    k = math.sqrt(max(reg.R2[0] * (1 - 1e-6) - e2, 0.0) / (1 + a * a))
    qt, s = -a * k * u, k * u
    state = {"t": [t], "q": [q1, q2], "r": [0.0, 0.0], "qt": qt.tolist(), "s": s.tolist()}
    return _certify(reg, state, "c"), state


def witness_rho_o(reg: Region, w: Array) -> tuple[float, dict[str, list[float]]]:
    """Certified lower bound of rho_o at ``w = (t, psi, q2, r, qt, s)``."""
    state = {
        "t": [float(w[0])],
        "q": [float(to_q1(reg.p, np.array(w[0]), w[1])), float(w[2])],
        "r": [float(x) for x in w[3:5]],
        "qt": [float(x) for x in w[5:7]],
        "s": [float(x) for x in w[7:9]],
    }
    return _certify(reg, state, "o"), state


def _certify(reg: Region, st: dict[str, list[float]], which: str) -> float:
    """Interval evaluation of the ratio at a state; 0 when the state is not provably inside."""
    p = reg.p
    T = _pt(st["t"][0])
    tr = P.trig_q(_pt(st["q"][0]), _pt(st["q"][1]))
    xd = P.xd_derivs(p, T, 3)
    lp = P.loop_at(p, T, tr, xd)
    r, qt, s = (tuple(_pt(x) for x in st[k]) for k in ("r", "qt", "s"))
    z = norm_iv((*lp.e, *r, *qt, *s))
    inside = (
        z.hi[0] <= math.sqrt(reg.R2[0])
        and P.sigma_min_J(p, tr.c2).lo[0] >= reg.floor
        and (p.branch * tr.s2).lo[0] > 0
    )
    if not inside or z.lo[0] <= 0:
        return 0.0
    if which == "c":
        qtd = (s[0] - p.alpha * qt[0], s[1] - p.alpha * qt[1])
        num = norm_iv(P.mv(lp.B, qtd))
    else:
        pa = P.path_at(p, xd)
        c0 = P.vsub(lp.N0, pa.qd2)
        lin = [P.mv(lp.Lr, r), P.mv(lp.Lqt, qt), P.mv(lp.Ls, s)]
        quad = P.nb_quadratic(p, tr, lp.Minv, r)
        num = norm_iv(tuple(c0[i] + lin[0][i] + lin[1][i] + lin[2][i] - quad[i] for i in range(2)))
    return float((num / z).lo[0])


def bracket_rho(
    reg: Region,
    which: str,
    *,
    tol: float,
    max_boxes: int,
    refine_evals: int = 300,
    progress: Progress | None = None,
) -> tuple[BBResult, float, dict[str, list[float]] | None]:
    """Branch-and-bound of rho_c (``which = "c"``) or rho_o (``"o"``) and the certified witness."""
    lo, hi = _boxes(reg, 24, 12, 4)
    scale = np.array([max(abs(w) for w in reg.p.omega), 1.0, SPLIT_Q2])
    fn = rho_c_objective(reg) if which == "c" else rho_o_objective(reg)
    res = branch_and_bound(
        fn, lo, hi, scale, tol=tol, max_boxes=max_boxes, min_width=1e-6, progress=progress
    )
    if res.witness is None:
        return res, 0.0, None
    wfun = witness_rho_c if which == "c" else witness_rho_o
    cert, state = wfun(reg, res.witness)
    better = _refine(reg, which, [*res.starts, res.witness], refine_evals)
    if better is not None:
        c2, s2 = wfun(reg, better)
        if c2 > cert:
            cert, state = c2, s2
    return res, cert, state


def initial_values(
    p: P.Plant2, q0: Array, dq0: Array, qh0: Array, y0: Array, ko1: Array, ko3: Array
) -> dict[str, tuple[float, float]]:
    """Brackets of ``||z(0)||`` (35), ``zeta_P`` (47) and ``V(0)`` (53) from the initial state."""
    a = p.alpha
    iv = [tuple(_pt(float(x[i])) for i in range(2)) for x in (q0, dq0, qh0, y0, ko1, ko3)]
    q, dq, qh, y, k1, k3 = iv
    T = _pt(0.0)
    xd = P.xd_derivs(p, T, 3)
    tr = P.trig_q(*q)
    e = P.vsub(xd[0], P.fk(p, tr))
    w = P.mv(P.jinv(p, tr), (xd[1][0] + a * e[0], xd[1][1] + a * e[1]))
    r = P.vsub(w, dq)
    qt = P.vsub(q, qh)
    dqh = tuple(y[i] + k1[i] * qt[i] + p.kc[i] * q[i] for i in range(2))  # (24)
    s = tuple(dq[i] - dqh[i] + a * qt[i] for i in range(2))  # (36)
    nd0 = P.path_at(p, xd).qd2
    zeta_p = sum(
        (k3[i] * Interval(qt[i].mig(), qt[i].mag()) - qt[i] * nd0[i] for i in range(1, 2)),
        start=k3[0] * Interval(qt[0].mig(), qt[0].mag()) - qt[0] * nd0[0],
    )  # (47)
    Mr = P.mv(P.mass(p, tr), r)
    v0 = 0.5 * (sqr(e[0]) + sqr(e[1]) + r[0] * Mr[0] + r[1] * Mr[1])
    v0 = v0 + 0.5 * (sqr(qt[0]) + sqr(qt[1]) + sqr(s[0]) + sqr(s[1])) + zeta_p  # (53)
    z = norm_iv((*e, *r, *qt, *s))
    return {
        "z0": (float(z.lo[0]), float(z.hi[0])),
        "zeta_P": (float(zeta_p.lo[0]), float(zeta_p.hi[0])),
        "V0": (float(v0.lo[0]), float(v0.hi[0])),
    }
