"""Build a run's blocks (plant, controller model, trajectory, observer, controller)."""

from __future__ import annotations

import functools
import inspect
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pydantic import ValidationError

from robotfb import registry
from robotfb.config import RobotSection, RunConfig, _PluginSection, format_validation_error
from robotfb.control.gains import Gains, broadcast_gain, derived_Ko2
from robotfb.control.task_space import TaskSpaceController
from robotfb.errors import ConfigError, UnknownNameError
from robotfb.observers.base import Array, Observer
from robotfb.robots.base import Robot
from robotfb.robots.validate import check_limits, nonfinite_option
from robotfb.sim.sensing import Sensor
from robotfb.trajectories.base import Trajectory


def _options(cls: Any, section: _PluginSection, where: str, source: str | None) -> Any:
    opts_model = getattr(cls, "Options", None)
    if opts_model is None:
        return section.options
    try:
        opts = opts_model(**section.options)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, source, (where,))) from exc
    bad = nonfinite_option(opts)
    if bad is not None:
        raise ConfigError(f"{_src(source)}[{where} -> {bad[0]}] must be finite (got {bad[1]:g})")
    return opts


def _load(reg: registry.Registry, name: str, where: str, source: str | None) -> Any:
    try:
        return reg.load(name)
    except UnknownNameError as exc:
        if source is None:
            raise
        raise UnknownNameError(f"{source}: [{where} -> name] {exc}") from exc


def build_robot(section: _PluginSection, source: str | None = None, where: str = "robot") -> Robot:
    """The robot named in ``section`` with its options."""
    cls = _load(registry.robots, section.name, where, source)
    try:
        return cls(_options(cls, section, where, source))
    except (ValueError, OSError) as exc:
        msg = str(exc)
        head, sep, rest = msg.partition(": ")
        if sep and head.isidentifier():  # "field: message" from the robot: name the field
            raise ConfigError(f"{_src(source)}[{where} -> {head}] {rest}") from exc
        raise ConfigError(f"{_src(source)}[{where}] {msg}") from exc


def task_dim(robot: Robot) -> int:
    """Number of task coordinates (``robot.m`` when it differs from the joint count)."""
    return int(getattr(robot, "m", robot.n))


def _model_section(cfg: RunConfig) -> RobotSection:
    """The controller's model: [robot] with [model]'s options on top (or [model] alone when it
    names another robot)."""
    assert cfg.model is not None
    name = cfg.model.get("name", cfg.robot.name)
    base = {"name": cfg.robot.name, **cfg.robot.options} if name == cfg.robot.name else {}
    return RobotSection.model_validate({**base, **cfg.model})


def build_trajectory(
    section: _PluginSection, source: str | None = None, x0: Array | None = None
) -> Trajectory:
    """The trajectory named in ``section``; ``x0`` (the initial task position) is passed to
    trajectories whose constructor takes it (those defined relative to the initial pose)."""
    cls = _load(registry.trajectories, section.name, "trajectory", source)
    opts = _options(cls, section, "trajectory", source)
    extra = {"x0": x0} if "x0" in _parameters(cls) else {}
    try:
        return cls(opts, **extra)
    except ValueError as exc:
        raise ConfigError(f"{_src(source)}[trajectory] {section.name}: {exc}") from exc


def build_observer(
    section: _PluginSection,
    n: int,
    dt: float,
    gains: Gains,
    source: str | None = None,
    *,
    sensor: Sensor | None = None,
    model: Robot | None = None,
) -> Observer:
    """The observer named in ``section``, for ``n`` joints at sample period ``dt`` (s).

    Observers whose constructor accepts the keywords ``sensor`` (the encoder model, e.g. for a
    Kalman filter's measurement noise) and ``model`` (the controller's robot model) get them.
    """
    cls = _load(registry.observers, section.name, "observer", source)
    opts = _options(cls, section, "observer", source)
    params = _parameters(cls)
    extra = {k: v for k, v in (("sensor", sensor), ("model", model)) if k in params}
    try:
        return cls(n, dt, gains, opts, **extra)
    except ValueError as exc:
        raise ConfigError(f"{_src(source)}[observer] {section.name}: {exc}") from exc


@functools.cache
def _parameters(cls: type) -> frozenset[str]:
    """The keyword names a plugin class's constructor takes (inspected once per class)."""
    return frozenset(inspect.signature(cls).parameters)


def _src(source: str | None) -> str:
    return f"{source}: " if source else ""


def _vec(value: Any, n: int, where: str, source: str | None, robot: str = "the robot") -> Array:
    try:
        return broadcast_gain(value, n, robot=robot)
    except ValueError as exc:
        raise ConfigError(f"{_src(source)}[{where}] {exc}") from None


@dataclass(frozen=True)
class Setup:
    """Everything a run needs, built and validated."""

    config: RunConfig
    plant: Robot
    model: Robot
    trajectory: Trajectory
    gains: Gains
    controller: TaskSpaceController
    observer: Observer
    q0: Array
    dq0: Array
    qh0: Array
    y0: Array
    sensor: Sensor
    torque_limit: Array | None
    #: the observer's initial state rule ("given" or "at-rest") and where it was set
    observer_start: str = "given"
    #: how the robot's defaults were chosen (robotfb.robots.defaults), shown in the settings
    defaults: dict[str, str] = field(default_factory=dict)

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.plant.n


def _observer_start(
    observer: Any, ic: Any, q0: Array, n: int, source: str | None, rname: str
) -> tuple[str, Array, Array]:
    """The observer's initial state: its own options (``start``, ``qh0`` and its auxiliary
    option, e.g. ``y0``) where it has them and they are set, else ``[initial] observer_init,
    qh0, y0`` (the older place, still read). Returns the rule (with where it came from),
    ``qh(0)`` and the auxiliary state."""
    o = getattr(observer, "options", None)
    own = getattr(o, "start", None)
    start = own or ic.observer_init
    rule = f"{start} ([observer] start)" if own else f"{start} ([initial] observer_init)"
    if start == "at-rest":
        qh0 = np.asarray(q0, float).copy()
        at_rest = getattr(observer, "at_rest_aux", None)
        return rule, qh0, (at_rest(qh0) if at_rest is not None else np.zeros(n))
    aux_name = getattr(type(observer), "aux_option", None)
    got_qh0 = getattr(o, "qh0", None)
    got_aux = getattr(o, aux_name, None) if aux_name else None
    qh0 = (
        _vec(ic.qh0, n, "initial -> qh0", source, rname)
        if got_qh0 is None
        else _vec(got_qh0, n, "observer -> qh0", source, rname)
    )
    aux = (
        _vec(ic.y0, n, "initial -> y0", source, rname)
        if got_aux is None
        else _vec(got_aux, n, f"observer -> {aux_name}", source, rname)
    )
    return rule, qh0, aux


def build(cfg: RunConfig, source: str | None = None) -> Setup:
    """Build and cross-check every block of a run (joint counts, vector lengths)."""
    plant = build_robot(cfg.robot, source)
    model = plant if cfg.model is None else build_robot(_model_section(cfg), source, "model")
    n = plant.n
    rname = f"robot {plant.name!r}"
    if model.n != n:
        raise ConfigError(f"{_src(source)}[model] has {model.n} joints, the robot has {n}")
    from robotfb.robots.defaults import resolve

    cfg, notes = resolve(cfg, plant, model)
    ic = cfg.initial
    q0 = plant.default_q0() if ic.q0 is None else _vec(ic.q0, n, "initial -> q0", source, rname)
    limits = getattr(plant, "position_limits", None)  # URDF robots: q0 within the joint limits
    if ic.q0 is not None and limits is not None:
        try:
            check_limits(q0, *limits, plant.joint_names, "q0")  # type: ignore[attr-defined]
        except ValueError as exc:
            raise ConfigError(f"{_src(source)}[initial -> q0] {str(exc)[4:]}") from None
    from robotfb.robots.linalg import singularity

    try:
        x0, J0 = model.kinematics(q0)
        hit = singularity(J0, cfg.stop.max_condition)
    except np.linalg.LinAlgError:
        hit = (float("inf"), 0.0)
    if hit is not None:
        where = "initial -> q0" if ic.q0 is not None else "robot -> q0"
        raise ConfigError(
            f"{_src(source)}[{where}] {q0.tolist()} is singular: cond(J) = {hit[0]:.3g} > "
            f"{cfg.stop.max_condition:g} (smallest singular value {hit[1]:.3g}); choose "
            "another initial configuration"
        )
    traj = build_trajectory(cfg.trajectory, source, x0)
    m = task_dim(model)
    if traj.n != m:
        raise ConfigError(
            f"{_src(source)}[trajectory] {traj.name!r} has {traj.n} task coordinates, "
            f"robot {plant.name!r} has {m}"
        )
    g = cfg.gains
    ko1 = _vec(g.Ko1, n, "gains -> Ko1", source, rname)
    gains = Gains(
        alpha=g.alpha,
        Ko1=ko1,
        Ko2=(
            derived_Ko2(g.alpha, ko1)
            if g.Ko2 is None
            else _vec(g.Ko2, n, "gains -> Ko2", source, rname)
        ),
        Ko3=_vec(g.Ko3, n, "gains -> Ko3", source, rname),
        Kc=_vec(g.Kc, n, "gains -> Kc", source, rname),
    )
    controller = TaskSpaceController(model, traj, gains)
    sn = cfg.sensing
    sensor = Sensor(n, sn.counts_per_rev, sn.noise_std, sn.delay, sn.seed)
    limit = cfg.actuation.torque_limit
    if limit == "urdf":
        eff = getattr(plant, "effort_limit", None)
        if eff is None:
            raise ConfigError(
                f'{_src(source)}[actuation -> torque_limit] "urdf" needs a URDF robot '
                f"({rname} has no effort limits)"
            )
        torque_limit = None if np.all(np.isinf(eff)) else np.asarray(eff, float)
    elif limit is None:
        torque_limit = None
    else:
        torque_limit = _vec(limit, n, "actuation -> torque_limit", source, rname)
    observer = build_observer(
        cfg.observer, n, cfg.simulation.dt, gains, source, sensor=sensor, model=model
    )
    start, qh0, y0 = _observer_start(observer, ic, q0, n, source, rname)
    return Setup(
        config=cfg,
        plant=plant,
        model=model,
        trajectory=traj,
        gains=gains,
        controller=controller,
        observer=observer,
        q0=np.asarray(q0, float),
        dq0=_vec(ic.dq0, n, "initial -> dq0", source, rname),
        sensor=sensor,
        torque_limit=torque_limit,
        qh0=qh0,
        y0=np.asarray(y0, float),
        observer_start=start,
        defaults=notes,
    )
