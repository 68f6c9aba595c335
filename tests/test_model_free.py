"""The paper's observer (24)-(25): equations by hand, discretisations, and their properties."""

import numpy as np
import pytest

from robotfb.context import BuildContext
from robotfb.control.gains import Gains
from robotfb.observers.base import observer_input
from robotfb.observers.model_free import ModelFreeObserver

GAINS = Gains.create(2, alpha=1.0, Ko1=[40.0, 30.0], Ko3=[5.0, 4.0], Kc=[10.0, 8.0])


def ctx_with(w):
    return np.asarray(w, float)


def test_rhs_equals_equations_by_hand():
    obs = ModelFreeObserver(context=BuildContext(2, 1e-3, GAINS))
    qh, y = np.array([0.1, -0.2]), np.array([0.3, 0.05])
    q, w = np.array([0.4, 0.35]), np.array([0.02, -0.01])
    qh_dot, y_dot = obs.rhs(np.concatenate([qh, y]), q, ctx_with(w))
    # (24): qh' = y + Ko1 qt + Kc q ; (25): y' = (Ko2 + I) qt + Ko3 Sgn(qt) - Kc w
    qt = [0.3, 0.55]
    ko2 = [1.0 * (40 - 1), 1.0 * (30 - 1)]  # Ko2 = alpha (Ko1 - alpha)
    assert qh_dot[0] == pytest.approx(0.3 + 40 * 0.3 + 10 * 0.4)
    assert qh_dot[1] == pytest.approx(0.05 + 30 * 0.55 + 8 * 0.35)
    assert y_dot[0] == pytest.approx((ko2[0] + 1) * qt[0] + 5 * 1 - 10 * 0.02)
    assert y_dot[1] == pytest.approx((ko2[1] + 1) * qt[1] + 4 * 1 - 8 * (-0.01))


@pytest.mark.parametrize("mode", ["implicit", "euler", "zoh"])
def test_step_output_is_eq24_at_the_sample(mode):
    obs = ModelFreeObserver(context=BuildContext(2, 1e-3, GAINS), discretization=mode)
    state = np.array([0.1, -0.2, 0.3, 0.05])
    q = np.array([0.4, 0.35])
    _, qh, qh_dot = obs.step(state, observer_input(q, ctx_with([0.0, 0.0])))
    np.testing.assert_allclose(qh, [0.1, -0.2])
    np.testing.assert_allclose(qh_dot, [0.3 + 40 * 0.3 + 10 * 0.4, 0.05 + 30 * 0.55 + 8 * 0.35])


@pytest.mark.parametrize("mode", ["implicit", "euler", "zoh"])
def test_step_is_consistent_with_rhs(mode):
    """Away from qt = 0 (where Sgn is smooth), (next - state)/dt -> rhs as dt -> 0, at O(dt)."""
    state = np.array([0.1, -0.2, 0.3, 0.05])
    q, c = np.array([0.4, 0.35]), ctx_with([0.02, -0.01])
    ref = np.concatenate(ModelFreeObserver(context=BuildContext(2, 1e-3, GAINS)).rhs(state, q, c))
    errs = []
    for dt in (1e-3, 1e-4):
        nxt, _, _ = ModelFreeObserver(context=BuildContext(2, dt, GAINS), discretization=mode).step(
            state, observer_input(q, c)
        )
        errs.append(np.abs((nxt - state) / dt - ref).max())
    assert errs[1] < 0.1
    assert errs[1] < errs[0] / 5 or errs[1] < 1e-9  # euler matches rhs exactly


def test_implicit_sign_inside_boundary_predicts_zero_error():
    """|qt| small: the implicit Sgn value makes the predicted next error exactly zero."""
    dt = 1e-3
    obs = ModelFreeObserver(context=BuildContext(2, dt, GAINS))
    q = np.array([0.4, 0.35])
    qh = q - np.array([1e-7, -2e-7])
    state = np.concatenate([qh, np.array([-3.0, -2.0])])
    nxt, _, qh_dot = obs.step(state, observer_input(q, ctx_with([0.1, 0.2])))
    predicted_q = q + dt * qh_dot
    np.testing.assert_allclose(predicted_q - nxt[:2], 0.0, atol=1e-18)


NO_SGN = Gains.create(2, alpha=1.0, Ko1=[40.0, 30.0], Ko3=1e-9, Kc=[10.0, 8.0])


@pytest.mark.parametrize(
    ("mode", "gains"), [("implicit", GAINS), ("implicit", NO_SGN), ("euler", NO_SGN)]
)
def test_constant_velocity_is_estimated_without_lag(mode, gains):
    """q = v t sampled exactly, w = v: the estimate converges to v (no lag bias).

    With Ko3 = 5 only the implicit Sgn settles exactly; explicit Euler chatters (next test).
    """
    dt, v = 1e-3, np.array([0.3, -0.2])
    obs = ModelFreeObserver(context=BuildContext(2, dt, gains), discretization=mode)
    state = obs.init(np.zeros(2), np.zeros(2), np.zeros(2))
    c = ctx_with(v)
    for k in range(20000):
        state, _, qh_dot = obs.step(state, observer_input(v * k * dt, c))
    np.testing.assert_allclose(qh_dot, v, atol=1e-9)


def test_explicit_sign_chatters():
    dt, v = 1e-3, np.array([0.3, -0.2])
    obs = ModelFreeObserver(context=BuildContext(2, dt, GAINS), discretization="euler")
    state = obs.init(np.zeros(2), np.zeros(2), np.zeros(2))
    errs = []
    for k in range(20000):
        state, _, qh_dot = obs.step(state, observer_input(v * k * dt, ctx_with(v)))
        errs.append(qh_dot - v)
    tail = np.array(errs[-2000:])
    assert np.abs(tail).max() > 1e-2  # limit cycle of a sampled relay
    assert np.abs(tail.mean(axis=0)).max() < 1e-3  # but about the right mean


def test_zoh_has_the_documented_lag():
    """Holding q over the sample lags it by dt/2: bias (Ko1 + Kc) q' dt / 2 (Ko3 ~ 0)."""
    dt, v = 1e-3, np.array([0.3, -0.2])
    obs = ModelFreeObserver(context=BuildContext(2, dt, NO_SGN), discretization="zoh")
    state = obs.init(np.zeros(2), np.zeros(2), np.zeros(2))
    for k in range(20000):
        state, _, qh_dot = obs.step(state, observer_input(v * k * dt, ctx_with(v)))
    np.testing.assert_allclose(qh_dot - v, (NO_SGN.Ko1 + NO_SGN.Kc) * v * dt / 2, rtol=0.02)


def test_zoh_matrices_are_the_exact_exponential():
    from scipy.linalg import expm

    dt = 2e-3
    obs = ModelFreeObserver(context=BuildContext(2, dt, GAINS), discretization="zoh")
    A = np.block([[-np.diag(GAINS.Ko1), np.eye(2)], [-np.diag(GAINS.Ko2 + 1), np.zeros((2, 2))]])
    np.testing.assert_allclose(obs.params.Ad, expm(A * dt), rtol=1e-12)
    np.testing.assert_allclose(
        obs.params.Bd, np.linalg.solve(A, obs.params.Ad - np.eye(4)), atol=1e-12
    )
