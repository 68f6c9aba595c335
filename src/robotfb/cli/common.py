"""Shared pieces of the ``robotfb`` command line: the Typer app, the one-line error handler,
the options every command shares and the loading of a run configuration from a file plus options.

Known errors (bad configuration, unknown names, unreadable files) print one red line on stderr
and exit with code 2; ``robotfb --debug ...`` shows the traceback instead.
"""

from __future__ import annotations

import traceback
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Annotated, Any

import typer

from robotfb.errors import RobotfbError, cut

app = typer.Typer(
    name="robotfb",
    help="Output-feedback task-space tracking of robot manipulators "
    "(model-free velocity observer (24)-(25) + controller (37)).",
    no_args_is_help=True,
    add_completion=True,
    context_settings={"help_option_names": ["-h", "--help"]},
    pretty_exceptions_enable=False,
    # plain click help: rich's help formatter costs ~0.25 s of imports on every --help
    rich_markup_mode=None,
)

_state: dict[str, Any] = {"debug": False, "sets": [], "source": None, "flags": {}}
#: the plugin of each section when the configuration names none
_DEFAULT_NAMES = {"robot": "planar2", "observer": "model-free", "trajectory": "paper"}


def _console(stderr: bool = False) -> Any:
    from rich.console import Console

    # soft_wrap: a line of text (a path written, a message) is never broken at the terminal's
    # width, so it can be copied and matched whole; tables still fit the width
    return Console(stderr=stderr, highlight=False, soft_wrap=True)


#: an error line longer than this is cut (a huge bad value is not echoed whole), characters
MAX_ERROR_LINE = 400


def print_errors(message: str) -> None:
    """Each line of ``message`` as one red ``error:`` line on stderr (long lines cut)."""
    from rich.text import Text

    err = _console(stderr=True)
    for line in message.splitlines() or ["error"]:
        err.print(Text.assemble(("error:", "red"), " ", cut(line, MAX_ERROR_LINE)), soft_wrap=True)


@contextmanager
def _user_errors() -> Iterator[None]:
    """Turn known errors into red lines and exit code 2 (``--debug`` adds the traceback).

    Floating-point RuntimeWarnings (overflow, invalid value) are not shown: a run's state is
    checked by the stop rules (non-finite or beyond ``[stop] state_bound``: stopped, exit 1,
    with the time and the cause), so the warning would only add a source-file path.
    """
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            yield
    except RobotfbError as exc:
        if _state["sets"] or _state["flags"]:
            from robotfb.cli.overrides import attribute

            exc = attribute(exc, _state["sets"], _state["source"], _state["flags"])
        if _state["debug"]:
            traceback.print_exc()
        print_errors(str(exc) or type(exc).__name__)
        raise typer.Exit(2) from None


def _version(value: bool) -> None:
    if value:
        from importlib.metadata import version

        typer.echo(f"robotfb {version('robotfb')}")
        raise typer.Exit()


@app.callback()
def _root(
    debug: Annotated[
        bool, typer.Option("--debug", help="Show tracebacks instead of one-line errors.")
    ] = False,
    version: Annotated[
        bool,
        typer.Option(
            "--version", callback=_version, is_eager=True, help="Print the version and exit."
        ),
    ] = False,
) -> None:
    _state["debug"] = debug


def _overrides(
    robot: str | None,
    observer: str | None,
    trajectory: str | None,
    dt: float | None,
    duration: float | None,
    base: dict[str, Any],
    sensing: dict[str, Any] | None = None,
    torque_limit: float | None = None,
) -> dict[str, Any]:
    """Command-line options as a config dict; a new plugin name replaces that whole section."""
    out: dict[str, Any] = {}
    sens = {k: v for k, v in (sensing or {}).items() if v is not None}
    if sens:
        out["sensing"] = sens
    if torque_limit is not None:
        out["actuation"] = {"torque_limit": torque_limit}
    for key, name in (("robot", robot), ("observer", observer), ("trajectory", trajectory)):
        if name is None:
            continue
        plugin, sep, arg = name.partition(":")
        section = base.get(key)
        if key == "robot" and sep:  # --robot urdf:PATH
            _check_robot_path(name, plugin, arg)
            out[key] = {"name": plugin, "path": arg}
        elif not isinstance(section, dict) or section.get("name", _DEFAULT_NAMES[key]) != name:
            out[key] = {"name": name}
    sim: dict[str, Any] = {}
    if dt is not None:
        sim["dt"] = dt
    if duration is not None:
        sim["duration"] = duration
    if sim:
        out["simulation"] = sim
    return out


def _check_robot_path(name: str, plugin: str, path: str) -> None:
    """``--robot PLUGIN:PATH`` needs a path and a robot that takes one (URDF robots)."""
    from robotfb import registry
    from robotfb.errors import RobotfbError, UnknownNameError

    if not path.strip():
        raise RobotfbError(f"--robot {cut(plugin)}: needs a file path after the colon "
                           f"(--robot {cut(plugin)}:PATH)")  # fmt: skip
    try:
        cls = registry.robots.load(plugin)
    except UnknownNameError:
        return  # named by merge_options
    fields = getattr(getattr(cls, "Options", None), "model_fields", {})
    if "path" not in fields:
        raise RobotfbError(
            f"--robot {cut(name)}: robot {plugin!r} takes no file (PLUGIN:PATH is for robots "
            "with a path option, e.g. urdf:arm.urdf)"
        )


#: the configuration place each shared option sets, so that errors name the option typed
FLAGS: dict[tuple[str, ...], str] = {
    ("simulation", "dt"): "--dt",
    ("simulation", "duration"): "--duration",
    ("sensing", "counts_per_rev"): "--counts",
    ("sensing", "noise_std"): "--noise",
    ("sensing", "seed"): "--seed",
    ("sensing", "delay"): "--delay",
    ("actuation", "torque_limit"): "--torque-limit",
}
_PLUGIN_FLAGS = {"robot": "--robot", "observer": "--observer", "trajectory": "--trajectory"}


def merge_options(data: dict[str, Any], over: dict[str, Any], source: str | None) -> dict[str, Any]:
    """The file's ``data`` with the command-line options ``over`` on top.

    Refuses an option aimed at a section the file gives as a value (``simulation = 5`` with
    ``--dt``) and an unknown plugin name of ``--robot/--observer/--trajectory`` (naming the
    flag). A plugin section named differently by a flag is replaced whole (the old plugin's
    options would not apply); the same plugin keeps the file's other keys (``--robot
    urdf:OTHER.urdf`` keeps q0, frame, ...).

    Raises
    ------
    ConfigError, UnknownNameError
        One line naming the section or the flag.
    """
    from robotfb import registry
    from robotfb.config import deep_merge
    from robotfb.errors import ConfigError, UnknownNameError

    for key, value in over.items():
        if key in data and not isinstance(data[key], dict):
            typed = [FLAGS[(key, k)] for k in value if (key, k) in FLAGS]
            flag = _PLUGIN_FLAGS.get(key) or " and ".join(typed) or "an option"
            raise ConfigError(
                f"{source}: [{key}] must be a table (got {cut(repr(data[key]))}); "
                f"{flag} cannot be combined with it"
            )
        if key in _PLUGIN_FLAGS:
            reg = {
                "robot": registry.robots,
                "observer": registry.observers,
                "trajectory": registry.trajectories,
            }[key]
            try:
                reg.load(value["name"])
            except UnknownNameError as exc:
                raise UnknownNameError(f"{_PLUGIN_FLAGS[key]}: {exc}") from None
    merged = deep_merge(data, over)
    for key in over:
        if key not in _PLUGIN_FLAGS:
            continue
        if data.get(key, {}).get("name", _DEFAULT_NAMES[key]) != over[key]["name"]:
            merged[key] = over[key]
    return merged


def _load(
    config: Path | None,
    overrides_fn: Any,
    sets: list[str] | None = None,
    q0: str | None = None,
) -> tuple[Any, str | None]:
    """The configuration: the file, the options, ``--q0`` and the ``--set`` values on top."""
    from robotfb.cli.overrides import as_dict, parse_q0, parse_sets
    from robotfb.config import deep_merge, parse_config, read_toml

    source = str(config) if config is not None else None
    _state["sets"], _state["source"], _state["flags"] = [], source, {}
    parsed = parse_sets(sets)
    _state["sets"] = parsed
    data = read_toml(config) if config is not None else {}
    over = overrides_fn(data)
    merged = merge_options(data, over, source)
    q = parse_q0(q0)
    if q is not None:
        merged = deep_merge(merged, {"initial": {"q0": q}})
    if parsed:
        merged = deep_merge(merged, as_dict(parsed))
    # an error names the option typed; a value given with --set is named by its --set
    # (robotfb.cli.overrides.attribute)
    set_keys = {tuple(k.split(".")) for k, _, _ in parsed}
    typed = {
        place: flag
        for place, flag in FLAGS.items()
        if isinstance(over.get(place[0]), dict)
        and place[1] in over[place[0]]
        and place not in set_keys
    }
    robot_over = over.get("robot")
    if isinstance(robot_over, dict) and "path" in robot_over and ("robot", "path") not in set_keys:
        typed[("robot", "path")] = "--robot"  # --robot urdf:PATH
    _state["flags"] = typed  # the errors of building the run name the option too
    return parse_config(merged, source, flags=typed), source


@dataclass(frozen=True)
class Scenario:
    """The scenario options a command was given (None: not given), by their parameter names."""

    config: Path | None = None
    robot: str | None = None
    observer: str | None = None
    trajectory: str | None = None
    dt: float | None = None
    duration: float | None = None
    counts: int | None = None
    noise: float | None = None
    seed: int | None = None
    delay: int | None = None
    torque_limit: float | None = None
    sets: list[str] | None = None
    q0: str | None = None

    @classmethod
    def of(cls, args: dict[str, Any], **replace: Any) -> Scenario:
        """The fields found among a command's ``args`` (its ``locals()``), then ``replace``."""
        names = {f.name for f in fields(cls)}
        return cls(**{**{k: v for k, v in args.items() if k in names}, **replace})


def _scenario(sc: Scenario) -> tuple[Any, str | None]:
    """The run configuration of a command: the file (if any) with the options, ``--q0`` and
    ``--set`` on top."""
    sensing = {
        "counts_per_rev": sc.counts,
        "noise_std": sc.noise,
        "seed": sc.seed,
        "delay": sc.delay,
    }
    return _load(
        sc.config,
        lambda base: _overrides(
            sc.robot,
            sc.observer,
            sc.trajectory,
            sc.dt,
            sc.duration,
            base,
            sensing,
            sc.torque_limit,
        ),
        sc.sets,
        sc.q0,
    )


ConfigOpt = Annotated[
    Path | None, typer.Option("--config", "-c", help="TOML run configuration (see examples/).")
]
RobotOpt = Annotated[
    str | None,
    typer.Option(
        "--robot", "-r", help="Robot name (robotfb robots) or urdf:PATH.", show_default="planar2"
    ),
]
ObserverOpt = Annotated[
    str | None,
    typer.Option(
        "--observer", "-o", help="Observer name (robotfb observers).", show_default="model-free"
    ),
]
TrajOpt = Annotated[
    str | None,
    typer.Option(
        "--trajectory",
        "-t",
        help="Trajectory name (robotfb trajectories).",
        show_default="paper; URDF robots: circle",
    ),
]
DtOpt = Annotated[
    float | None, typer.Option("--dt", help="Control sample period, s.", show_default="0.001")
]
DurOpt = Annotated[
    float | None,
    typer.Option("--duration", help="Simulated time, s.", show_default="60; URDF robots: 20"),
]
CountsOpt = Annotated[
    int | None,
    typer.Option(
        "--counts", help="Encoder counts per revolution (quantization).", show_default="ideal"
    ),
]
NoiseOpt = Annotated[
    float | None,
    typer.Option(
        "--noise", help="Gaussian noise std on the encoder reading, rad.", show_default="0"
    ),
]
SeedOpt = Annotated[
    int | None, typer.Option("--seed", help="Seed of the sensor noise.", show_default="0")
]
DelayOpt = Annotated[
    int | None,
    typer.Option("--delay", help="Measurement delay, whole samples.", show_default="0"),
]
TorqueOpt = Annotated[
    float | None,
    typer.Option(
        "--torque-limit", help="Torque saturation, N m (every joint).", show_default="none"
    ),
]
JsonOpt = Annotated[
    bool, typer.Option("--json", help="Print settings and metrics as JSON (only JSON on stdout).")
]
SetOpt = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        "-s",
        metavar="KEY=VALUE",
        help="KEY=VALUE for any configuration key, dotted (repeatable), e.g. "
        "--set gains.Ko1=60 --set robot.frame=tool0; VALUE is a TOML value or a string.",
        show_default=False,
    ),
]
Q0Opt = Annotated[
    str | None,
    typer.Option(
        "--q0",
        metavar="Q1,Q2,...",
        help="Initial joint positions, rad, comma-separated ([initial] q0).",
        show_default="the robot's default",
    ),
]
