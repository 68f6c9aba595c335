"""Run configuration: pydantic v2 models of a TOML file, and the builders of a run's blocks.

A configuration file mirrors these sections (every key optional; the defaults are the paper's
Section V scenario with this project's documented reconstructions)::

    [robot]        name = "planar2"  (+ the robot's own options, e.g. l2 = 0.6)
    [model]        the controller's model, if not the plant: options overriding [robot]'s
    [trajectory]   name = "paper"    (+ options)
    [observer]     name = "model-free" (+ options)
    [controller]   name = "paper" (+ options): the control law
    [gains]        alpha, Ko1, Ko2 (optional: alpha (Ko1 - alpha)), Ko3, Kc
    [initial]      q0, dq0, qh0, y0
    [simulation]   dt, duration, integrator, substeps, record_every
    [sensing]      counts_per_rev, noise_std, delay, seed
    [actuation]    torque_limit     [plant]  coulomb, joint_limits, ... (the plant's only)
    [stop]         state_bound, max_condition
    [observers.NAME]  options of observer NAME when `robotfb compare` runs it

Errors name their place, e.g. ``cfg.toml: [gains -> Ko1] must be > 0 (got -3)``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from robotfb.config_files import robot_class, self_contained
from robotfb.errors import ConfigError
from robotfb.origins import format_validation_error, show
from robotfb.tomlfile import read_toml

# ----------------------------------------------------------------------------------------------
# value types


def _number(v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise ValueError(f"must be a number (got {v!r})")
    try:
        f = float(v)
    except OverflowError:  # an integer beyond the float range
        raise ValueError(f"must be finite (got an integer of {len(str(abs(v)))} digits)") from None
    if not math.isfinite(f):
        raise ValueError(f"must be finite (got {v!r})")
    return f


def _vector(v: Any) -> tuple[float, ...]:
    if isinstance(v, list | tuple):
        if not v:
            raise ValueError("must not be empty")
        return tuple(_number(x) for x in v)
    if isinstance(v, np.ndarray):
        return tuple(_number(float(x)) for x in v.ravel())
    raise ValueError(f"must be a list of numbers (got {v!r})")


def _scalar_or_vector(v: Any) -> float | tuple[float, ...]:
    if isinstance(v, list | tuple | np.ndarray):
        return _vector(v)
    return _number(v)


def _positive(v: Any) -> float:
    f = _number(v)
    if f <= 0:
        raise ValueError(f"must be > 0 (got {v!r})")
    return f


def _positive_gain(v: Any) -> float | tuple[float, ...]:
    val = _scalar_or_vector(v)
    vals = val if isinstance(val, tuple) else (val,)
    if any(x <= 0 for x in vals):
        shown = v if not isinstance(v, np.ndarray) else v.tolist()
        raise ValueError(f"must be > 0 (got {shown!r})".replace("'", ""))
    return val


PositiveNumber = Annotated[float, BeforeValidator(_positive)]
PositiveGain = Annotated[float | tuple[float, ...], BeforeValidator(_positive_gain)]
Vector = Annotated[tuple[float, ...], BeforeValidator(_vector)]
ScalarOrVector = Annotated[float | tuple[float, ...], BeforeValidator(_scalar_or_vector)]


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class _PluginSection(BaseModel):
    """A plugin name plus that plugin's own options (validated by the plugin's Options model)."""

    model_config = ConfigDict(extra="allow", frozen=True)

    name: str

    @property
    def options(self) -> dict[str, Any]:
        """The plugin's options (every key but ``name``)."""
        return dict(self.model_extra or {})


class RobotSection(_PluginSection):
    """``[robot]``: which robot to simulate (``robotfb robots`` lists them) and its options."""

    name: str = Field("planar2", description="registered robot name")


class TrajectorySection(_PluginSection):
    """``[trajectory]``: the desired task motion and its options."""

    name: str = Field("paper", description="registered trajectory name")


class ObserverSection(_PluginSection):
    """``[observer]``: the velocity observer and its options."""

    name: str = Field("model-free", description="registered observer name")


class ControllerSection(_PluginSection):
    """``[controller]``: the control law (``robotfb controllers`` lists them) and its options."""

    name: str = Field("paper", description="registered controller name")


class GainsSection(_Section):
    """``[gains]``: the paper's gains; each of Ko1, Ko2, Ko3, Kc a scalar or per-joint vector.

    The defaults are Section V's: alpha = 1, Ko1 = 40, Ko3 = 5, Kc = 10, Ko2 = alpha (Ko1 - alpha).
    """

    alpha: PositiveNumber = Field(1.0, description="alpha of (27)-(28), 1/s")
    Ko1: PositiveGain = Field(40.0, description="observer gain Ko1 of (24), 1/s")
    Ko2: PositiveGain | None = Field(
        None, description="observer gain Ko2 of (25), 1/s^2; default alpha (Ko1 - alpha)"
    )
    Ko3: PositiveGain = Field(5.0, description="observer Sgn gain Ko3 of (25), rad/s^2")
    Kc: PositiveGain = Field(10.0, description="controller gain Kc of (24), (25), (37)")

    @field_validator("Ko2", mode="after")
    @classmethod
    def _ko2_relation(cls, ko2_value: Any, info: ValidationInfo) -> Any:
        alpha, ko1_value = info.data.get("alpha"), info.data.get("Ko1")
        if ko2_value is None or alpha is None or ko1_value is None:
            return ko2_value  # alpha or Ko1 invalid: reported on their own
        ko1 = np.atleast_1d(np.asarray(ko1_value, float))
        ko2 = np.atleast_1d(np.asarray(ko2_value, float))
        if ko1.size != ko2.size and 1 not in (ko1.size, ko2.size):
            return ko2_value  # length mismatch is reported against the robot's joint count
        expected = alpha * (ko1 - alpha)
        if not np.allclose(ko2, expected, rtol=1e-9, atol=1e-12):
            raise ValueError(
                f"must equal alpha (Ko1 - alpha I) = "
                f"{show(expected if expected.size > 1 else expected[0])} (the relation the "
                f"observer analysis (42) relies on; got {show(ko2_value)}); omit Ko2 to derive it"
            )
        return ko2_value

    @model_validator(mode="after")
    def _derived_ko2_positive(self) -> GainsSection:
        if self.Ko2 is not None:
            return self  # an explicit Ko2 is checked (> 0, the relation) on its own
        ko1 = np.atleast_1d(np.asarray(self.Ko1, float))
        if np.any(ko1 <= self.alpha):
            ko2 = self.alpha * (ko1 - self.alpha)
            raise ValueError(
                f"Ko1 = {show(self.Ko1)} must exceed alpha = {show(self.alpha)}: the derived "
                f"Ko2 = alpha (Ko1 - alpha I) = {show(ko2 if ko2.size > 1 else ko2[0])} must be "
                "positive (the relation the observer analysis (42) relies on)"
            )
        ko2 = self.alpha * (ko1 - self.alpha)
        if not np.all(np.isfinite(ko2)):
            raise ValueError(
                f"the derived Ko2 = alpha (Ko1 - alpha I) overflows (alpha = {show(self.alpha)}, "
                f"Ko1 = {show(self.Ko1)}); choose smaller gains"
            )
        return self


class InitialSection(_Section):
    """``[initial]``: initial conditions. Unset q0 is the robot's default (planar2: the paper's)."""

    q0: Vector | None = Field(None, description="q(0), rad; default: the robot's default q0")
    dq0: ScalarOrVector = Field(0.0, description="q'(0), rad/s (paper: at rest)")
    qh0: ScalarOrVector = Field(0.0, description="observer qh(0), rad (project default 0)")
    y0: ScalarOrVector = Field(0.0, description="observer auxiliary y(0), rad/s (default 0)")
    observer_init: Literal["given", "at-rest"] = Field(
        "given",
        description="given: qh0 and y0 as set (default, the paper's zeros); at-rest: the observer "
        "starts at the first measurement with a zero velocity estimate (qh0 = q0, and for the "
        "model-free observer y0 = -Kc q0 so that qh'(0) = 0)",
    )

    @model_validator(mode="after")
    def _init_mode(self) -> InitialSection:
        if self.observer_init == "at-rest":
            clash = sorted({"qh0", "y0"} & self.model_fields_set)
            if clash:
                raise ValueError(
                    f'{" and ".join(clash)} cannot be given with observer_init = "at-rest" '
                    "(which sets them)"
                )
        return self


class SimulationSection(_Section):
    """``[simulation]``: control sample period, horizon and plant integration."""

    dt: PositiveNumber = Field(
        1e-3, description="control sample period, s (observer and controller run at it)"
    )
    duration: PositiveNumber = Field(60.0, description="simulated time, s")
    integrator: Literal["rk4", "euler"] = Field(
        "rk4", description="plant integrator between samples (torque held)"
    )
    substeps: int = Field(1, ge=1, description="plant integration steps per sample period")
    record_every: int = Field(1, ge=1, description="keep every k-th sample in the time series")
    engine: Literal["auto", "fast", "reference"] = Field(
        "auto",
        description="auto: the compiled loop when it covers the run (planar2 or a URDF robot "
        "with a built-in observer), else the reference numpy loop; fast: require the compiled "
        "loop; reference: the numpy loop (URDF robots: Pinocchio's Python bindings)",
    )

    @property
    def n_steps(self) -> int:
        """Number of sample periods in the run: samples are k dt for k = 0..n_steps."""
        return math.floor(self.duration / self.dt + 1e-9)

    @model_validator(mode="after")
    def _steps(self) -> SimulationSection:
        if self.dt > self.duration:
            raise ValueError(f"dt ({self.dt:g} s) must not exceed duration ({self.duration:g} s)")
        return self


class SensingSection(_Section):
    """``[sensing]``: the joint encoders (the control sample period is ``[simulation] dt``)."""

    counts_per_rev: int | None = Field(
        None, ge=2, description="encoder counts per revolution (quantum 2 pi / counts); none: ideal"
    )
    noise_std: Annotated[float, BeforeValidator(_number)] = Field(
        0.0, ge=0, description="additive Gaussian noise on the reading, rad (standard deviation)"
    )
    delay: int = Field(0, ge=0, description="measurement delay, whole samples")
    seed: int = Field(0, ge=0, description="seed of the noise generator (same seed, same run)")


def _torque_limit(v: Any) -> Any:
    if v is None or v == "urdf":
        return v
    if isinstance(v, str):
        raise ValueError(f'must be a number, a list of numbers or "urdf" (got {v!r})')
    return _positive_gain(v)


class ActuationSection(_Section):
    """``[actuation]``: actuator limits."""

    torque_limit: Annotated[
        float | tuple[float, ...] | Literal["urdf"] | None, BeforeValidator(_torque_limit)
    ] = Field(
        None,
        description='torque saturation per joint, N m (scalar or per joint), or "urdf" for '
        "the URDF effort limits (0 there means no limit); none: no limit",
    )


NonNegative = Annotated[float, BeforeValidator(_number), Field(ge=0)]
_coulomb = lambda v: v if v == "urdf" else _scalar_or_vector(v)
Coulomb = Annotated[float | tuple[float, ...] | Literal["urdf"], BeforeValidator(_coulomb)]


class PlantSection(_Section):
    """``[plant]``: plant effects the controller's model lacks, off by default (plant_effects)."""

    coulomb: Coulomb = Field(0.0, description='Fc per joint, N m, or "urdf" (its friction)')
    coulomb_velocity: PositiveNumber = Field(0.01, description="v_s of Fc tanh(q'/v_s), rad/s")
    joint_limits: bool = Field(False, description="stops at the URDF's limits or limit_*")
    limit_lower: Vector | None = Field(None, description="lower stops per joint, rad")
    limit_upper: Vector | None = Field(None, description="upper stops per joint, rad")
    limit_stiffness: PositiveNumber = Field(1e4, description="stop stiffness k, N m/rad")
    limit_damping: NonNegative = Field(100.0, description="stop damping d, N m s/rad")
    rotor_inertia: ScalarOrVector = Field(0.0, description="per joint, kg m^2, on M's diagonal")
    torque_time_constant: NonNegative = Field(0.0, description="torque lag T, s (0: none)")
    torque_rate_limit: PositiveGain | None = Field(None, description="|tau'| bound, N m/s")


class StopSection(_Section):
    """``[stop]``: rules that end a diverging run (reported with time and cause)."""

    state_bound: PositiveNumber = Field(
        1e4, description="stop when any |q| (rad), |q'| (rad/s) or observer state exceeds it"
    )
    max_condition: Annotated[float, BeforeValidator(_number)] = Field(
        1e4, gt=1, description="stop when cond(J) = sigma_max / sigma_min exceeds it (singular)"
    )


class RunConfig(_Section):
    """A whole run: robot, trajectory, observer, gains, initial conditions, simulation, stops."""

    robot: RobotSection = Field(default_factory=RobotSection)
    model: dict[str, Any] | None = Field(
        None,
        description="the controller's model when it differs from the plant: options that "
        "override [robot]'s (e.g. mass_scale = 1.2, payload = 0.5), or a whole robot section "
        "with another name",
    )
    trajectory: TrajectorySection = Field(default_factory=TrajectorySection)
    observer: ObserverSection = Field(default_factory=ObserverSection)
    controller: ControllerSection = Field(default_factory=ControllerSection)
    gains: GainsSection = Field(default_factory=GainsSection)
    initial: InitialSection = Field(default_factory=InitialSection)
    simulation: SimulationSection = Field(default_factory=SimulationSection)
    sensing: SensingSection = Field(default_factory=SensingSection)
    actuation: ActuationSection = Field(default_factory=ActuationSection)
    plant: PlantSection = Field(default_factory=PlantSection)
    stop: StopSection = Field(default_factory=StopSection)
    observers: dict[str, dict[str, Any]] = Field(
        default_factory=dict,
        description="options per observer name for `robotfb compare`, e.g. [observers.high-gain]",
    )
    controllers: dict[str, dict[str, Any]] = Field(
        default_factory=dict,
        description="options per controller name for `robotfb compare --controller`, e.g. "
        "[controllers.pd-gravity]",
    )


# ----------------------------------------------------------------------------------------------
# loading


def with_robot_defaults(data: dict[str, Any]) -> dict[str, Any]:
    """``data`` on top of the robot plugin's ``run_defaults`` (trajectory, initial, ...).

    A plugin section (robot, trajectory, observer) that the user names differently from the
    default replaces the default section whole.
    """
    robot = data.get("robot", {})
    defaults = getattr(
        robot_class(robot.get("name", "planar2") if isinstance(robot, dict) else None),
        "run_defaults",
        None,
    )
    if not defaults:
        return data
    out = dict(data)
    for key, dval in defaults.items():
        uval = out.get(key)
        if uval is None:
            out[key] = dval
        elif isinstance(uval, dict) and isinstance(dval, dict):
            if "name" in dval and uval.get("name", dval["name"]) != dval["name"]:
                continue
            out[key] = deep_merge(dval, uval)
    return out


def parse_config(data: dict[str, Any], source: str | None = None) -> RunConfig:
    """Validate a plain dict (e.g. read from TOML) into a :class:`RunConfig`, on top of the
    robot plugin's run defaults, self-contained (:func:`self_contained`).

    Raises
    ------
    ConfigError
        With one line per problem, each naming its place (:func:`where`: with an
        :class:`Origins` as ``source``, the flag or ``--set`` that gave the value).
    """
    _check_ints(data, source)
    data = self_contained(with_robot_defaults(data))
    try:
        cfg = RunConfig.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, source)) from exc
    _check_length(cfg.simulation, source)
    n_steps, delay = cfg.simulation.n_steps, cfg.sensing.delay
    if delay > n_steps:  # before a delay line of that many samples is allocated
        from robotfb.origins import where

        raise ConfigError(
            f"{where(source, ('sensing', 'delay'), flag_colon=False)} {delay} samples is longer "
            f"than the run ({n_steps} sample periods): the controller would never see a "
            "measurement"
        )
    return cfg


#: plant steps below which a run is not checked against the time limit here (the engine's
#: estimate, :func:`robotfb.sim.engine.check_size`, still applies to every run)
_MANY_STEPS = 1e10


def _check_length(sim: SimulationSection, source: Any) -> None:
    """Refuse a run whose plant steps cannot end within the engine's time limit even at its
    cheapest measured step cost (or overflow a count), naming the values that made it long:
    duration, dt and, when above 1, substeps (the flag, ``--set`` or file field of each)."""
    samples = sim.duration / sim.dt
    steps = (samples + 1.0) * sim.substeps
    if steps < _MANY_STEPS:
        return
    from robotfb.origins import where
    from robotfb.sim.engine import _STEP_COST, MAX_SECONDS

    est = steps * _STEP_COST[0]  # the compiled engine at 2 joints: the cheapest there is
    if math.isfinite(est) and est <= MAX_SECONDS:
        return
    names = [
        f"{where(source, ('simulation', 'duration'), flag_colon=False)} = {sim.duration:g} s",
        f"{where(source, ('simulation', 'dt'), flag_colon=False)} = {sim.dt:g} s",
    ]
    if sim.substeps > 1:
        names.append(f"{where(source, ('simulation', 'substeps'), flag_colon=False)} = "
                     f"{sim.substeps}")  # fmt: skip
    hours = f"at least {est / 3600:.3g} h" if math.isfinite(est) else "more than can be counted"
    raise ConfigError(
        f"{' and '.join(names)}: {samples:.3g} samples x {sim.substeps} substeps = {steps:.3g} "
        f"plant steps: {hours} on this engine (limit {MAX_SECONDS / 3600:g} h); shorten the "
        "duration, raise dt or lower substeps"
    )


def _check_ints(data: dict[str, Any], source: str | None) -> None:
    """Refuse an integer outside TOML's 64-bit range anywhere in ``data`` (a file or a flag
    can give one: Python's TOML reader does not bound them), naming its place."""
    from robotfb.cli.overrides import check_ints
    from robotfb.origins import where

    stack: list[tuple[tuple[str, ...], Any]] = [((), data)]
    while stack:
        loc, v = stack.pop()
        if isinstance(v, dict):
            stack.extend(((*loc, str(k)), x) for k, x in v.items())
            continue
        try:
            check_ints(v)
        except ValueError as exc:
            raise ConfigError(f"{where(source, loc, flag_colon=False)} is {exc}") from None


def deep_merge(base: dict[str, Any], override: dict[str, Any]) -> dict[str, Any]:
    """``base`` updated recursively by ``override`` (override wins); inputs are not modified."""
    out = dict(base)
    for k, v in override.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = deep_merge(out[k], v)
        else:
            out[k] = v
    return out


def load_config(
    path: str | Path | None = None, overrides: dict[str, Any] | None = None
) -> RunConfig:
    """The run configuration from a TOML file (or the defaults) with ``overrides`` applied."""
    data = read_toml(path) if path is not None else {}
    if overrides:
        data = deep_merge(data, overrides)
    return parse_config(data, str(path) if path is not None else None)
