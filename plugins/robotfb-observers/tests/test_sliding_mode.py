"""The sliding-mode controller plugin: registered through its entry point, the conformance
check against its equation in numpy, the boundary layer, and a closed-loop run on robotfb's
compiled driver."""

from __future__ import annotations

import numpy as np
from robotfb_observers.sliding_mode import SlidingModeController, reference

from robotfb import registry, simulate
from robotfb.context import BuildContext
from robotfb.control.conformance import check_controller
from robotfb.control.gains import Gains
from robotfb.robots.planar2 import Planar2


def _ctrl(**opts):
    robot = Planar2()
    ctx = BuildContext(n=2, dt=1e-3, gains=Gains.create(2, 1.0, 40, 5, 10), model=robot,
                       q0=robot.default_q0())  # fmt: skip
    return SlidingModeController(SlidingModeController.Options(**opts), ctx)


def test_registered_and_conforming():
    assert registry.controllers.load("sliding-mode") is SlidingModeController
    assert check_controller(_ctrl(), reference)["reference"]


def test_switching_term_saturates_outside_the_boundary_layer():
    """Far outside the layer the switching part is J^T K sgn(s): doubling the error leaves the
    torque's switching part as it is (only the model part changes, by the lam e' terms)."""
    c = _ctrl(phi=1e-6)
    q = c.q0.copy()
    x, _ = c.model.kinematics(q)
    z = np.zeros(2)
    t1 = c.step(q, q, z, x + 0.01, z, z)
    t2 = c.step(q, q, z, x + 0.02, z, z)
    np.testing.assert_allclose(t1, t2, rtol=1e-12)  # at rest, xd' = 0: only sat(s) depends on e


def test_tracks_the_paper_scenario_on_the_compiled_driver():
    r = simulate({"controller": {"name": "sliding-mode"}, "observer": {"name": "exact"},
                  "simulation": {"duration": 3.0}})  # fmt: skip
    assert r.completed and r.settings["engine"].startswith("fast")
    e = np.linalg.norm(r.e, axis=1)
    assert e[-1] < 1e-2 * e[0]
