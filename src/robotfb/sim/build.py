"""Build a run: its blocks (plant, controller model, trajectory, gains, controller, observer,
sensor, actuation) apart from its configuration and its initial state.

Every block class is constructed the same way, ``cls(options, context)`` with a
:class:`~robotfb.context.BuildContext`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from robotfb import registry
from robotfb.config import RobotSection, RunConfig, _PluginSection
from robotfb.context import BuildContext
from robotfb.control.base import ControllerBase
from robotfb.control.gains import Gains, broadcast_gain, derived_Ko2
from robotfb.errors import ConfigError, UnknownNameError
from robotfb.observers.base import Array, Observer
from robotfb.origins import format_validation_error
from robotfb.origins import where as at
from robotfb.robots.base import Robot
from robotfb.robots.validate import check_limits, nonfinite_option
from robotfb.sim.sensing import Sensor
from robotfb.trajectories.base import Trajectory


def _options(cls: Any, section: _PluginSection, where: str, source: str | None) -> Any:
    opts_model = cls.Options
    if opts_model is None:
        return section.options
    from robotfb.validators import bool_option

    flag = bool_option(opts_model, section.options)
    if flag is not None:
        place = at(source, f"{where} -> {flag[0]}")
        raise ConfigError(f"{place} must be a number (got {flag[1]!r})")
    try:
        opts = opts_model(**section.options)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, source, (where,))) from exc
    bad = nonfinite_option(opts)
    if bad is not None:
        raise ConfigError(f"{at(source, f'{where} -> {bad[0]}')} must be finite (got {bad[1]:g})")
    return opts


def _load(reg: registry.Registry, name: str, where: str, source: str | None) -> Any:
    try:
        return reg.load(name)
    except UnknownNameError as exc:
        named = at(source, (where, "name"))
        if named.startswith("["):  # neither a file nor the command line to name
            raise
        raise UnknownNameError(f"{named} {exc}") from exc


@dataclass
class BuildCache:
    """What the runs of one batch share instead of building it per run: the robots whose
    methods are robotfb's own (planar2, the URDF robots, the stock robots; a URDF robot takes
    milliseconds to read and check), one per distinct validated section (name and options to
    the last bit, the carried URDF text included), place (plant or model) and source.

    A robot is read-only once built: its kernels take their parameters at call time and each
    run gets its own scratch (``work()``), so a shared robot gives every run the same blocks,
    bit for bit, as building it alone. A plugin's robot with methods of its own is built per
    run (they may keep state). A robot that fails to build is not kept: each run that names
    it gets the error.
    """

    robots: dict[Any, Robot] = field(default_factory=dict)
    #: trajectory grids by :func:`robotfb.sim.batch.grid_key` (filled by ``run_many``)
    grids: dict[Any, Any] = field(default_factory=dict)


def exact(value: Any) -> Any:
    """A hashable, exact form of validated option values (floats by their bits)."""
    if isinstance(value, dict):
        return tuple(sorted((k, exact(v)) for k, v in value.items()))
    if isinstance(value, list | tuple):
        return tuple(exact(v) for v in value)
    if isinstance(value, np.ndarray):
        return (value.dtype.str, value.shape, value.tobytes())
    if isinstance(value, float):
        return ("f", float(value).hex())
    return value


def build_robot(
    section: _PluginSection,
    source: str | None = None,
    where: str = "robot",
    cache: BuildCache | None = None,
) -> Robot:
    """The robot named in ``section`` with its options (from ``cache`` when it holds it)."""
    if cache is None:
        return _build_robot(section, source, where)
    cls = _load(registry.robots, section.name, where, source)
    if not _shareable(cls):
        return _build_robot(section, source, where)
    key = (where, source, cls, exact(section.model_dump()))
    robot = cache.robots.get(key)
    if robot is None:
        robot = cache.robots[key] = _build_robot(section, source, where)
    return robot


def _shareable(cls: Any) -> bool:
    """Whether the robots of class ``cls`` may be shared by runs (:class:`BuildCache`): every
    method is robotfb's own (a plugin class that only sets options and class data, such as
    the stock robots, is shared; one with a method of its own is built per run)."""
    import types

    own = (types.FunctionType, property, staticmethod, classmethod)
    for k in getattr(cls, "__mro__", ()):
        if k is object or str(k.__module__).startswith("robotfb."):
            continue
        if any(isinstance(v, own) for v in vars(k).values()):
            return False
    return isinstance(cls, type)


def _build_robot(section: _PluginSection, source: str | None, where: str) -> Robot:
    cls = _load(registry.robots, section.name, where, source)
    try:
        opts = _options(cls, section, where, source)
        with registry.blame([cls], "while the run was built", whole=True):
            return cls(opts, BuildContext(source=source))
    except (ValueError, OSError) as exc:
        msg = str(exc)
        head, sep, rest = msg.partition(": ")
        if sep and head.isidentifier():  # "field: message" from the robot: name the field
            raise ConfigError(f"{at(source, f'{where} -> {head}')} {rest}") from exc
        raise ConfigError(f"{at(source, where)} {msg}") from exc


def task_dim(robot: Robot) -> int:
    """Number of task coordinates (``robot.m`` when it differs from the joint count)."""
    return int(robot.m or robot.n)


def _model_section(cfg: RunConfig) -> RobotSection:
    """The controller's model: [robot] with [model]'s options on top (or [model] alone when it
    names another robot)."""
    assert cfg.model is not None
    name = cfg.model.get("name", cfg.robot.name)
    base = {"name": cfg.robot.name, **cfg.robot.options} if name == cfg.robot.name else {}
    return RobotSection.model_validate({**base, **cfg.model})


def _build_block(
    reg: registry.Registry, where: str, section: _PluginSection, context: BuildContext
) -> Any:
    """The block named in ``section`` from ``reg``; its errors name ``[where]``."""
    source = context.source
    cls = _load(reg, section.name, where, source)
    opts = _options(cls, section, where, source)
    try:
        with registry.blame([cls], "while the run was built", whole=True):
            return cls(opts, context)
    except ValueError as exc:
        raise ConfigError(f"{at(source, where)} {section.name}: {exc}") from exc


def build_trajectory(section: _PluginSection, context: BuildContext) -> Trajectory:
    """The trajectory named in ``section`` (``context.x0``: the initial task position, for
    trajectories defined relative to it)."""
    return _build_block(registry.trajectories, "trajectory", section, context)


def build_observer(section: _PluginSection, context: BuildContext) -> Observer:
    """The observer named in ``section``, for ``context.n`` joints at the sample period
    ``context.dt`` (s), with the run's gains, sensor and controller model in ``context``."""
    return _build_block(registry.observers, "observer", section, context)


def build_controller(section: _PluginSection, context: BuildContext) -> ControllerBase:
    """The controller named in ``section`` (``robotfb controllers``), over the controller's
    ``context.model`` with the run's gains and ``context.q0``."""
    return _build_block(registry.controllers, "controller", section, context)


def _vec(value: Any, n: int, where: str, source: str | None, robot: str = "the robot") -> Array:
    try:
        return broadcast_gain(value, n, robot=robot)
    except ValueError as exc:
        raise ConfigError(f"{at(source, where)} {exc}") from None


@dataclass(frozen=True)
class Blocks:
    """The built blocks of a run, wired together (like a Drake Diagram): the plant, the
    controller's model, the trajectory, the gains, the controller, the observer, the sensor
    and the actuator saturation (``torque_limit``, N m, None for none)."""

    plant: Robot
    model: Robot
    trajectory: Trajectory
    gains: Gains
    controller: ControllerBase
    observer: Observer
    sensor: Sensor
    torque_limit: Array | None
    #: the actuator dynamics (:data:`robotfb.sim.actuator.ActuatorParams`), or None for none
    actuator: Any = None

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.plant.n

    def plugins(self) -> list[Any]:
        """The blocks made by plugins (plant, model, trajectory, observer, controller), for
        :func:`robotfb.registry.blame`."""
        return [self.plant, self.model, self.trajectory, self.observer, self.controller]


@dataclass(frozen=True)
class InitialState:
    """The initial state of a run: the plant's ``q0`` (rad), ``dq0`` (rad/s), the observer's
    ``qh0`` (rad) and auxiliary state ``y0``, and the rule that set the observer's (``rule``:
    "given" or "at-rest", with where it was set)."""

    q0: Array
    dq0: Array
    qh0: Array
    y0: Array
    rule: str = "given"


@dataclass(frozen=True)
class Setup:
    """A run ready to go: its built ``blocks``, its resolved ``config`` (the simulation and stop
    settings, and what a saved run records) and its ``initial`` state, kept apart."""

    blocks: Blocks
    config: RunConfig
    initial: InitialState
    #: how the robot's defaults were chosen (robotfb.robots.defaults), shown in the settings
    defaults: dict[str, str] = field(default_factory=dict)

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.blocks.plant.n

    def settings(self) -> dict[str, Any]:
        """Every setting of the run (defaults and the paper's missing values included)."""
        cfg, b, ic = self.config, self.blocks, self.initial
        sim = cfg.simulation
        gains = b.gains.as_dict()
        gains["Ko2 source"] = "derived: alpha (Ko1 - alpha I)" if cfg.gains.Ko2 is None else "given"
        lim = b.torque_limit
        out = {
            "robot": b.plant.name,
            "robot parameters": b.plant.describe(),
            "trajectory": b.trajectory.name,
            "trajectory parameters": b.trajectory.describe(),
            "observer": b.observer.name,
            "observer parameters": b.observer.describe(),
            "controller": b.controller.name,
            "controller parameters": b.controller.describe(),
            "gains": gains,
            "dt [s] (sample period, not in the paper)": sim.dt,
            "duration [s]": sim.duration,
            "integrator": f"{sim.integrator} x {sim.substeps} per sample, torque held (ZOH)",
            "initial": {
                "q0 [rad]": ic.q0.tolist(),
                "dq0 [rad/s]": ic.dq0.tolist(),
                "observer start": ic.rule,
                "qh0 [rad] (not in the paper)": ic.qh0.tolist(),
                "y0 [rad/s] (not in the paper)": ic.y0.tolist(),
            },
            "sensing": b.sensor.describe(),
            "torque limit [N m]": "none" if lim is None else lim.tolist(),
            **self._actuator(),
            "stop": {"state_bound": cfg.stop.state_bound, "max_condition": cfg.stop.max_condition},
            "metrics": _metric_windows(sim.duration),
        }
        if self.defaults:
            out["robot defaults"] = dict(self.defaults)
        return out

    def _actuator(self) -> dict[str, Any]:
        """The actuator dynamics' settings (none when off)."""
        if self.blocks.actuator is None:
            return {}
        p = self.config.plant
        rate = p.torque_rate_limit
        return {
            "actuator dynamics (not in the controller's model)": {
                "torque time constant [s]": p.torque_time_constant,
                "torque rate limit [N m/s]": "none" if rate is None else rate,
                "update": "once per plant step, exact lag step response, rate-limited",
            }
        }


def _metric_windows(duration: float) -> dict[str, Any]:
    """The windows of the run's metrics (not in the paper; robotfb.analysis.metrics)."""
    from robotfb.analysis.metrics import TAIL_FRACTION, TAIL_MAX, tail_window
    from robotfb.sim.online import TRANSIENT

    return {
        "tail window [s]": tail_window(duration),
        "tail window rule": f"the last {TAIL_FRACTION:.0%} of the run, at most {TAIL_MAX:g} s",
        "transient [s]": TRANSIENT,
    }


def _observer_start(
    observer: Any, ic: Any, q0: Array, vec: Callable[[Any, str], Array]
) -> tuple[str, Array, Array]:
    """The observer's initial state: its own options (``start``, ``qh0`` and its auxiliary
    option, e.g. ``y0``) where it has them and they are set, else ``[initial] observer_init,
    qh0, y0`` (the older place, still read). Returns the rule (with where it came from),
    ``qh(0)`` and the auxiliary state (``vec(value, place)`` makes a per-joint vector)."""
    o = observer.options
    own = getattr(o, "start", None)
    start = own or ic.observer_init
    rule = f"{start} ([observer] start)" if own else f"{start} ([initial] observer_init)"
    if start == "at-rest":
        qh0 = np.asarray(q0, float).copy()
        return rule, qh0, observer.at_rest_aux(qh0)
    aux_name = observer.aux_option
    got_qh0 = getattr(o, "qh0", None)
    got_aux = getattr(o, aux_name, None) if aux_name else None
    qh0 = vec(ic.qh0, "initial -> qh0") if got_qh0 is None else vec(got_qh0, "observer -> qh0")
    if got_aux is None:
        return rule, qh0, vec(ic.y0, "initial -> y0")
    return rule, qh0, vec(got_aux, f"observer -> {aux_name}")


def build(cfg: RunConfig, source: str | None = None, cache: BuildCache | None = None) -> Setup:
    """Build and cross-check every block of a run (joint counts, vector lengths); ``cache``:
    the robots the runs of a batch share (:class:`BuildCache`)."""
    plant = build_robot(cfg.robot, source, cache=cache)
    model = plant if cfg.model is None else build_robot(_model_section(cfg), source, "model", cache)
    n = plant.n
    rname = f"robot {plant.name!r}"

    def vec(value: Any, where: str) -> Array:
        return _vec(value, n, where, source, rname)

    if model.n != n:
        raise ConfigError(f"{at(source, 'model')} has {model.n} joints, the robot has {n}")
    from robotfb.robots.defaults import resolve

    cfg, notes = resolve(cfg, plant, model)
    ic = cfg.initial
    q0 = plant.default_q0() if ic.q0 is None else vec(ic.q0, "initial -> q0")
    limits = plant.position_limits  # URDF robots: q0 within the joint limits
    if ic.q0 is not None and limits is not None:
        try:
            check_limits(q0, *limits, plant.joint_names, "q0")  # type: ignore[attr-defined]
        except ValueError as exc:
            raise ConfigError(f"{at(source, 'initial -> q0')} {str(exc)[4:]}") from None
    from robotfb.robots.linalg import singularity

    try:
        x0, J0 = model.kinematics(q0)
        hit = singularity(J0, cfg.stop.max_condition)
    except np.linalg.LinAlgError:
        hit = (float("inf"), 0.0)
    if hit is not None:
        where = "initial -> q0" if ic.q0 is not None else "robot -> q0"
        raise ConfigError(
            f"{at(source, where)} {q0.tolist()} is singular: cond(J) = {hit[0]:.3g} > "
            f"{cfg.stop.max_condition:g} (smallest singular value {hit[1]:.3g}); choose "
            "another initial configuration"
        )
    traj = build_trajectory(cfg.trajectory, BuildContext(n=n, x0=x0, source=source))
    m = task_dim(model)
    if traj.n != m:
        raise ConfigError(
            f"{at(source, 'trajectory')} {traj.name!r} has {traj.n} task coordinates, "
            f"robot {plant.name!r} has {m}"
        )
    from robotfb.trajectories.base import check_output

    with registry.blame([traj], "while the run was built"):
        why = check_output(traj, m, cfg.simulation.dt)
    if why is not None:
        plugin = registry.plugin_error(traj, why, "while the run was built")
        raise plugin or ConfigError(f"{at(source, 'trajectory')} {traj.name}: {why}")
    why = traj.check_workspace(model, q0)  # None unless the trajectory checks it
    if why is not None:
        raise ConfigError(f"{at(source, 'trajectory')} {traj.name}: {why}")
    g = cfg.gains
    ko1 = vec(g.Ko1, "gains -> Ko1")
    ko2 = derived_Ko2(g.alpha, ko1) if g.Ko2 is None else vec(g.Ko2, "gains -> Ko2")
    gains = Gains(g.alpha, ko1, ko2, vec(g.Ko3, "gains -> Ko3"), vec(g.Kc, "gains -> Kc"))
    sn = cfg.sensing
    sensor = Sensor(n, sn.counts_per_rev, sn.noise_std, sn.delay, sn.seed)
    limit = cfg.actuation.torque_limit
    if limit == "urdf":
        eff = plant.effort_limit
        if eff is None:
            raise ConfigError(
                f'{at(source, "actuation -> torque_limit")} "urdf" needs a URDF robot '
                f"({rname} has no effort limits)"
            )
        torque_limit = None if np.all(np.isinf(eff)) else np.asarray(eff, float)
    elif limit is None:
        torque_limit = None
    else:
        torque_limit = vec(limit, "actuation -> torque_limit")
    ctx = BuildContext(n, cfg.simulation.dt, gains, sensor, model, x0, source, q0)
    controller = build_controller(cfg.controller, ctx)
    controller.trajectory = traj
    observer = build_observer(cfg.observer, ctx)
    start, qh0, y0 = _observer_start(observer, ic, q0, vec)
    plant, actuator = _plant_effects(cfg, plant, vec, source, q0)
    blocks = Blocks(plant, model, traj, gains, controller, observer, sensor, torque_limit, actuator)
    dq0 = vec(ic.dq0, "initial -> dq0")
    initial = InitialState(np.asarray(q0, float), dq0, qh0, np.asarray(y0, float), start)
    return Setup(blocks, cfg, initial, notes)


def _plant_effects(
    cfg: RunConfig,
    plant: Robot,
    vec: Callable[[Any, str], Array],
    source: str | None,
    q0: Any = None,
) -> tuple[Robot, Any]:
    """The simulated plant with ``[plant]``'s effects (the robot itself when none is on) and
    the actuator dynamics (None when off)."""
    from robotfb.robots import plant_effects
    from robotfb.sim.actuator import actuator_params

    sec, sim = cfg.plant, cfg.simulation
    try:
        wrapped = plant_effects.from_config(sec, plant, lambda v, f: vec(v, f"plant -> {f}"), q0)
    except ValueError as exc:
        field, _, msg = str(exc).partition(": ")
        raise ConfigError(f"{at(source, f'plant -> {field}')} {msg}") from None
    actuator = None
    if sec.torque_time_constant > 0 or sec.torque_rate_limit is not None:
        rate = sec.torque_rate_limit
        rate = None if rate is None else vec(rate, "plant -> torque_rate_limit")
        actuator = actuator_params(sec.torque_time_constant, rate, plant.n, sim.dt / sim.substeps)
    return (plant if wrapped is None else wrapped), actuator


RunLike = Any  # dict | RunConfig | str | Path | None


def as_config(config: RunLike = None, source: str | None = None) -> tuple[RunConfig, str | None]:
    """The :class:`RunConfig` of a dict, RunConfig, TOML path or None, and its source name.

    Raises
    ------
    robotfb.errors.ConfigError
        For an invalid configuration or unreadable file.
    TypeError
        For another type.
    """
    from robotfb.config import load_config, parse_config

    if config is None:
        return RunConfig(), source
    if isinstance(config, RunConfig):
        return config, source
    if isinstance(config, dict):
        return parse_config(config, source), source
    if isinstance(config, str | Path):
        return load_config(config), str(config)
    raise TypeError(
        f"a run is a dict, a RunConfig, a TOML path or None (got {type(config).__name__})"
    )


def as_setup(
    config: RunLike = None, source: str | None = None, cache: BuildCache | None = None
) -> Setup:
    """A built :class:`Setup` of anything :func:`as_config` takes (a Setup is returned as it
    is); ``cache``: the robots the runs of a batch share (:class:`BuildCache`)."""
    if isinstance(config, Setup):
        return config
    cfg, src = as_config(config, source)
    return build(cfg, src, cache)
