"""Every observer on known signals, against its theory; the Kalman gain against closed forms;
a conformance check run on every registered observer."""

import math

import numpy as np
import pytest

from robotfb import registry
from robotfb.context import BuildContext
from robotfb.control.gains import Gains
from robotfb.observers.base import observer_input
from robotfb.observers.dirty_derivative import DirtyDerivativeObserver
from robotfb.observers.exact import ExactObserver
from robotfb.observers.high_gain import HighGainObserver
from robotfb.observers.kalman import KalmanObserver, discrete_model, steady_state_gain
from robotfb.observers.levant import LevantObserver
from robotfb.observers.model_free import ModelFreeObserver
from robotfb.sim.sensing import Sensor

DT = 1e-3
G1 = Gains.create(1, alpha=1.0, Ko1=40.0, Ko3=5.0, Kc=10.0)
Z1 = np.zeros(1)


def ctx(w=Z1, true_dq=None):
    return {"w": np.asarray(w, float), "dq_true": true_dq}


def run_on(obs, signal, deriv, T=20.0, sensor=None, w_is_true=False, settle=10.0, dt=DT):
    """Velocity-estimation error after `settle` s on a sampled signal."""
    sensor = sensor or Sensor(1)
    st = obs.init(sensor.fresh().read(np.array([signal(0.0)])), Z1, Z1)
    errs = []
    for k in range(round(T / dt)):
        t = k * dt
        qm = sensor.read(np.array([signal(t)]))
        c = ctx(w=[deriv(t)] if w_is_true else Z1, true_dq=np.array([deriv(t)]))
        st, _, v = obs.step(st, observer_input(qm, **c))
        if t >= settle:
            errs.append(v[0] - deriv(t))
    return np.array(errs)


def test_model_free_on_sine():
    """(42) with r = 0 (w = q'): Ko3 = 5 >= |q''| + |q'''| / alpha, so qt, s -> 0; the sampled
    estimate is off by the first-order dt/2 max|q''| of the scheme (continuous time: exact)."""
    err = run_on(
        ModelFreeObserver(context=BuildContext(1, DT, G1)), math.sin, math.cos, w_is_true=True
    )
    assert np.abs(err).max() < DT / 2 * 1.05
    err2 = run_on(
        ModelFreeObserver(context=BuildContext(1, DT / 2, G1)),
        math.sin,
        math.cos,
        w_is_true=True,
        dt=DT / 2,
    )
    assert np.abs(err).max() / np.abs(err2).max() == pytest.approx(2.0, rel=0.05)


def test_high_gain_on_sine_error_is_eps_a1_over_a2_times_acceleration():
    """Quasi-steady error of Khalil's observer: q' - vh = (a1 eps / a2) q'' + O(eps^2)."""
    errs = {}
    for eps in (0.02, 0.01):
        err = run_on(HighGainObserver(context=BuildContext(1, DT, G1), eps=eps), math.sin, math.cos)
        errs[eps] = np.abs(err).max()
        assert errs[eps] == pytest.approx(2 * eps, rel=0.1)  # a1 = 2, a2 = 1, max |q''| = 1
    assert errs[0.02] / errs[0.01] == pytest.approx(2.0, rel=0.1)


def test_high_gain_rejects_too_small_eps():
    with pytest.raises(ValueError, match="too small"):
        HighGainObserver(context=BuildContext(1, DT, G1), eps=0.001)


@pytest.mark.parametrize("b", [30.0, 100.0])
def test_dirty_derivative_matches_its_exact_frequency_response(b):
    """Steady state on sin t equals Re(H(e^{j w dt}) e^{j w t}), H the discrete filter."""
    obs = DirtyDerivativeObserver(context=BuildContext(1, DT, G1), bandwidth=b)
    a = math.exp(-b * DT)
    z = np.exp(1j * DT)
    H = (1 - a) * (1 - 1 / z) / (DT * (1 - a / z))
    st = obs.init(np.array([0.0]), Z1, Z1)
    worst = 0.0
    for k in range(20000):
        t = k * DT
        st, qh, v = obs.step(st, observer_input(np.array([math.sin(t)]), **ctx()))
        if t > 5:
            expected = (H * np.exp(1j * t) / 1j).real  # input sin t = Im e^{jt} = Re(e^{jt}/j)
            worst = max(worst, abs(v[0] - expected))
        assert qh[0] == math.sin(t)  # qh is the reading
    assert worst < 1e-9


def test_levant_noise_free_and_quantized():
    """Levant's accuracy: O(L dt) without noise, O(sqrt(L eps)) with |noise| <= eps."""
    L = 2.0  # >= max |q''| = 1
    err = run_on(LevantObserver(context=BuildContext(1, DT, G1), L=L), math.sin, math.cos)
    assert np.abs(err).max() < L * DT
    s = Sensor(1, counts_per_rev=4096)
    eps = s.delta / 2
    errq = run_on(
        LevantObserver(context=BuildContext(1, DT, G1), L=L), math.sin, math.cos, sensor=s
    )
    assert np.abs(errq).max() < 3 * math.sqrt(L * eps)


def test_levant_exact_on_ramp():
    err = run_on(
        LevantObserver(context=BuildContext(1, DT, G1)),
        lambda t: 0.3 * t,
        lambda t: 0.3,
        T=5,
        settle=2,
    )
    assert np.abs(err).max() < 1e-9


@pytest.mark.parametrize(
    ("model", "signal", "deriv"),
    [
        ("cv", lambda t: 0.3 * t, lambda t: 0.3),
        ("ca", lambda t: 0.5 * t * t, lambda t: t),
    ],
)
def test_kalman_exact_on_its_model_polynomial(model, signal, deriv):
    """A noise-free polynomial of the model's order is tracked with zero steady-state error."""
    err = run_on(
        KalmanObserver(context=BuildContext(1, DT, G1, model=model)), signal, deriv, T=6, settle=4
    )
    assert np.abs(err).max() < 1e-8


@pytest.mark.parametrize("lam_target", [1e-3, 0.1, 2.0])
def test_kalman_cv_gain_is_the_alpha_beta_closed_form(lam_target):
    """Kalata (1984): lambda = sigma_a dt^2 / sigma_v, alpha, beta in closed form."""
    sv = 1e-3
    sa = lam_target * sv / DT**2
    K = steady_state_gain(DT, "cv", sa, sv)
    lam = sa * DT**2 / sv
    r = math.sqrt(lam**2 + 8 * lam)
    alpha = -(lam**2 + 8 * lam - (lam + 4) * r) / 8
    beta = (lam**2 + 4 * lam - lam * r) / 4
    assert K[0] == pytest.approx(alpha, rel=1e-8)
    assert K[1] * DT == pytest.approx(beta, rel=1e-8)


def test_kalman_ca_gain_against_riccati_iteration():
    sj, sv = 200.0, 4e-4
    F, G, H = discrete_model(DT, "ca")
    Q = sj**2 * np.outer(G, G)
    P = np.eye(3)
    for _ in range(200000):
        S = H @ P @ H + sv**2
        K = P @ H / S
        P_new = F @ (P - np.outer(K, H @ P)) @ F.T + Q
        if np.abs(P_new - P).max() < 1e-18:
            break
        P = P_new
    K_iter = P @ H / (H @ P @ H + sv**2)
    np.testing.assert_allclose(steady_state_gain(DT, "ca", sj, sv), K_iter, rtol=1e-6)


def test_kalman_measurement_noise_from_encoder():
    s = Sensor(1, counts_per_rev=4096, noise_std=2e-4)
    k = KalmanObserver(context=BuildContext(1, DT, G1, sensor=s))
    assert k.meas_std == pytest.approx(math.sqrt((2 * math.pi / 4096) ** 2 / 12 + 4e-8))
    assert (
        KalmanObserver(context=BuildContext(1, DT, G1)).meas_std == 1e-5
    )  # ideal sensing: the documented floor


def test_exact_returns_true_velocity():
    assert registry.observers.load("exact") is ExactObserver  # the registered one
    obs = ExactObserver(None, BuildContext(1, DT, G1))
    st = obs.init(Z1, Z1, Z1)
    _, qh, v = obs.step(st, observer_input(np.array([0.3]), **ctx(true_dq=np.array([1.25]))))
    assert qh[0] == 0.3 and v[0] == 1.25
