"""Every block is constructed as cls(options, BuildContext): the context gives what it needs."""

import pytest

from robotfb.config import ObserverSection, RunConfig, TrajectorySection
from robotfb.context import BuildContext
from robotfb.errors import ConfigError
from robotfb.robots.planar2 import Planar2
from robotfb.sim.build import build, build_observer, build_trajectory
from robotfb.sim.sensing import Sensor


def test_the_observer_gets_the_model_and_the_sensor_from_the_context():
    s = build(RunConfig())
    hg = ObserverSection(name="high-gain", model_based=True)
    with pytest.raises(ConfigError, match="needs the controller's robot model"):
        build_observer(hg, BuildContext(2, 1e-3, s.blocks.gains))
    obs = build_observer(hg, BuildContext(2, 1e-3, s.blocks.gains, model=Planar2()))
    assert obs.inputs == frozenset({"model_acceleration"})
    sensor = Sensor(2, 4096, 1e-3)
    k = build_observer(ObserverSection(name="kalman"), BuildContext(2, 1e-3, sensor=sensor))
    assert k.meas_std == pytest.approx(sensor.measurement_variance() ** 0.5)


def test_a_relative_trajectory_gets_x0_from_the_context():
    circle = TrajectorySection(name="circle", radius=0.1)
    with pytest.raises(ConfigError, match="needs the robot's initial task position"):
        build_trajectory(circle, BuildContext())
    tr = build_trajectory(circle, BuildContext(x0=[0.3, 0.4]))
    assert tr.derivatives(0.0, 0)[0].tolist() == [0.3, 0.4]


def test_the_built_setup_keeps_blocks_config_and_initial_state_apart():
    s = build(RunConfig.model_validate({"initial": {"q0": [0.5, 0.6]}}))
    assert s.initial.q0.tolist() == [0.5, 0.6] and s.initial.rule.startswith("given")
    assert s.blocks.controller.gains is s.blocks.gains
    assert s.blocks.observer.dt == s.config.simulation.dt
    assert s.settings()["initial"]["q0 [rad]"] == [0.5, 0.6]
