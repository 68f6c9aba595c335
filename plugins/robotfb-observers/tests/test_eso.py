"""The extended state observer plugin: its gain against the closed form of Miklosovic, Radke &
Gao (2006), its poles, exactness for constant acceleration, the conformance check, and the
paper scenario on robotfb's compiled driver."""

from __future__ import annotations

import numpy as np
import pytest
from robotfb_observers.eso import ExtendedStateObserver, discrete_gain

from robotfb import registry, simulate
from robotfb.context import BuildContext
from robotfb.observers.base import observer_input
from robotfb.observers.conformance import check_observer


@pytest.mark.parametrize(("dt", "omega0"), [(1e-3, 150.0), (1e-3, 40.0), (2e-4, 500.0)])
def test_gain_is_the_published_closed_form_and_places_the_triple_pole(dt, omega0):
    Phi, L, beta = discrete_gain(dt, omega0)
    # Miklosovic, Radke & Gao (2006), current discrete ESO of a second-order plant
    ref = [1 - beta**3, 1.5 * (1 - beta) ** 2 * (1 + beta) / dt, (1 - beta) ** 3 / dt**2]
    np.testing.assert_allclose(L, ref, rtol=1e-9)
    A = (np.eye(3) - np.outer(L, [1.0, 0.0, 0.0])) @ Phi
    # a triple eigenvalue: the characteristic polynomial is (z - beta)^3
    np.testing.assert_allclose(np.poly(A), np.poly([beta] * 3), atol=1e-12)


def test_exact_for_constant_acceleration():
    dt, a = 1e-3, np.array([2.0, -0.5])
    obs = ExtendedStateObserver(context=BuildContext(2, dt, None), omega0=100.0)
    st = obs.init(np.zeros(2), np.zeros(2), np.zeros(2))
    for k in range(3000):
        t = k * dt
        st, qh, v = obs.step(st, observer_input(0.5 * a * t * t, tau_prev=np.zeros(2)))
    np.testing.assert_allclose(v, a * t, rtol=1e-9)
    np.testing.assert_allclose(qh, 0.5 * a * t * t, rtol=1e-9)
    np.testing.assert_allclose(st[4:], a, rtol=1e-7)  # the extended state: q''


def test_input_gain_uses_the_previous_torque():
    obs = ExtendedStateObserver(context=BuildContext(1, 1e-3, None), b0=2.0)
    st = obs.init(np.zeros(1), np.zeros(1), np.zeros(1))
    nxt, _, _ = obs.step(st, observer_input(np.zeros(1), tau_prev=np.array([3.0])))
    # predicted velocity dt b0 tau, corrected by L2 (0 - dt^2/2 b0 tau)
    L = obs.params.L
    dt = 1e-3
    assert nxt[1] == pytest.approx(dt * 6.0 - L[1] * dt * dt / 2 * 6.0, rel=1e-12)


def test_registered_and_conformant():
    assert registry.observers.load("eso") is ExtendedStateObserver
    out = check_observer(ExtendedStateObserver(context=BuildContext(3, 1e-3, None)))
    assert out["kernels"]


def test_paper_scenario_on_the_compiled_driver():
    r = simulate({"observer": {"name": "eso"}, "simulation": {"duration": 20.0}})
    assert r.settings["engine"] == "fast (compiled)"
    m = r.metrics()
    assert r.completed and m["final_abs_e"] < 5e-5 and m["rms_abs_e_tail"] < 5e-5
    ref = simulate({"observer": {"name": "eso"},
                    "simulation": {"duration": 1.0, "engine": "reference"}})  # fmt: skip
    np.testing.assert_allclose(r.e[: ref.t.size], ref.e, rtol=0, atol=1e-12)
