"""The library's conformance checks, run on every registered observer (each option value of
its Options model) and every registered robot that builds with its defaults: the registry is
the case list."""

from __future__ import annotations

import numpy as np
import pytest

from robotfb import registry
from robotfb.config import ObserverSection
from robotfb.context import BuildContext
from robotfb.control.gains import Gains
from robotfb.kernels import has_kernels
from robotfb.observers.conformance import check_observer, option_variants
from robotfb.robots.conformance import check_robot
from robotfb.sim.build import build_observer
from robotfb.sim.sensing import Sensor

OBSERVERS = [
    (name, opts)
    for name in registry.observers.names()
    for opts in option_variants(registry.observers.load(name))
]


@pytest.mark.parametrize(("name", "opts"), OBSERVERS, ids=lambda x: str(x))
def test_observer_conformance(name, opts):
    n, dt = 2, 1e-3
    gains = Gains.create(n, alpha=1.0, Ko1=40.0, Ko3=5.0, Kc=10.0)
    from robotfb.robots.planar2 import Planar2

    ctx = BuildContext(n, dt, gains, sensor=Sensor(n, 4096), model=Planar2())
    obs = build_observer(ObserverSection(name=name, **opts), ctx)
    out = check_observer(obs)
    assert out["steps"] == 200
    assert out["kernels"] == has_kernels(obs)


def test_check_observer_catches_a_broken_observer():
    from robotfb.observers.levant import LevantObserver

    class Mutating(LevantObserver):
        kernels = None

        def init(self, q_meas, qh0, aux0):
            return np.concatenate([q_meas, np.zeros(self.n)])

        def step(self, state, inp):
            state[0] += 1.0  # modifies the state passed in
            return state.copy(), inp.q, np.zeros(self.n)

    with pytest.raises(AssertionError, match="modified the state"):
        check_observer(Mutating(context=BuildContext(2, 1e-3)))


@pytest.mark.parametrize("name", registry.robots.names())
def test_robot_conformance(name):
    cls = registry.robots.load(name)
    try:
        robot = cls()
    except (TypeError, ValueError) as exc:  # needs options (urdf: a path): tested elsewhere
        pytest.skip(f"{name} does not build without options: {exc}")
    rng = np.random.default_rng(2)
    q = robot.default_q0() + rng.uniform(-0.2, 0.2, robot.n)
    v = rng.uniform(-1, 1, robot.n)
    r = check_robot(robot, q, v)
    assert r["jacobian"] < 1e-6 and r["jacobian_dot"] < 1e-5
    assert r["mass_symmetry"] < 1e-12 and r["mass_min_eig"] > 0
    assert r["property4"] < 1e-5 and r["forward_dynamics"] < 1e-9
    if has_kernels(robot):  # the compiled family equals the Python model
        for k in ("kernel_x", "kernel_J", "kernel_jdot_w", "kernel_M", "kernel_bias",
                  "kernel_friction", "kernel_accel", "kernel_solve"):  # fmt: skip
            assert r[k] < 1e-9, (k, r[k])
