"""Shared pieces of the ``robotfb`` command line: the Typer app, the one-line error handler,
the options every command shares and the loading of a run configuration from a file plus options.

Known errors (bad configuration, unknown names, unreadable files) print one red line on stderr
and exit with code 2; ``robotfb --debug ...`` shows the traceback instead.
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
import traceback
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, get_type_hints

import typer
from typer.core import TyperGroup

from robotfb.cli.flags import json_option
from robotfb.errors import DPI_MAX, RobotfbError, cut

if TYPE_CHECKING:
    from robotfb.origins import Origins


class _Group(TyperGroup):
    """The app's command group: ``--help`` lists each command with its whole summary (the
    docstring's first paragraph), wrapped, not cut at 45 characters with "..."."""

    def format_commands(self, ctx: Any, formatter: Any) -> None:
        rows = []
        for name in self.list_commands(ctx):
            cmd = self.get_command(ctx, name)
            if cmd is None or cmd.hidden:
                continue
            text = cmd.short_help or (cmd.help or "").strip().split("\n\n")[0]
            rows.append((name, " ".join(text.split())))
        if rows:
            with formatter.section("Commands"):
                formatter.write_dl(rows)


def _names(kind: str, incomplete: str, extra: tuple[str, ...] = ()) -> list[str]:
    """Registered names of ``kind`` (and ``extra``) that start with ``incomplete``."""
    from robotfb import registry

    names = [*getattr(registry, kind).names(), *extra]
    return [n for n in names if n.startswith(incomplete)]


def complete_robot(incomplete: str) -> list[str]:
    """Shell completion of ``--robot``: the registered robots and ``urdf:``."""
    return _names("robots", incomplete, ("urdf:",))


def complete_observer(incomplete: str) -> list[str]:
    """Shell completion of ``--observer``: the registered observers."""
    return _names("observers", incomplete)


def complete_controller(incomplete: str) -> list[str]:
    """Shell completion of ``--controller``: the registered controllers."""
    return _names("controllers", incomplete)


def complete_trajectory(incomplete: str) -> list[str]:
    """Shell completion of ``--trajectory``: the registered trajectories."""
    return _names("trajectories", incomplete)


app = typer.Typer(
    cls=_Group,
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


#: ``robotfb --debug``: the one switch of the process the error handler reads
_debug = {"on": False}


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
    import click

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            yield
    except RobotfbError as exc:
        if _debug["on"]:
            traceback.print_exc()
        print_errors(str(exc) or type(exc).__name__)
        raise typer.Exit(getattr(exc, "exit_code", 2)) from None
    except KeyboardInterrupt:  # Ctrl-C where no command keeps anything: 130, not "Aborted!"
        import gc

        if _debug["on"]:
            traceback.print_exc()
        _console(stderr=True).print("interrupted", markup=False)
        gc.freeze()  # as robotfb.cli.sweep.exit_interrupted: no slow last collection
        raise typer.Exit(130) from None
    except (click.exceptions.Exit, click.ClickException, click.exceptions.Abort):
        raise
    except (Exception, SystemExit) as exc:  # a plugin's code outside a run (a check, a model)
        from robotfb import registry

        if isinstance(exc, SystemExit) and registry.is_interrupt(exc):
            raise
        err = registry.attribute_loaded(exc, "while the command ran")
        if err is None:
            raise
        if _debug["on"]:
            traceback.print_exc()
        print_errors(str(err))
        raise typer.Exit(err.exit_code) from None


def not_nan(value: float | None) -> float | None:
    """A Typer callback: NaN is not a value of a float option (Typer's ``min``/``max`` let it
    through)."""
    if value is not None and value != value:
        raise typer.BadParameter("must be a number (got nan)")
    return value


def positive(finite: bool = False) -> Callable[[float | None], float | None]:
    """A Typer callback for a float option that must be > 0 (Typer's ``min`` is inclusive),
    and finite when ``finite``."""

    def check(value: float | None) -> float | None:
        if value is not None and (not value > 0 or (finite and value == float("inf"))):
            what = "a finite number > 0" if finite else "> 0"
            raise typer.BadParameter(f"must be {what} (got {value:g})")
        return value

    return check


#: ``--jobs`` at most this many worker processes per CPU this process may use: each is a whole
#: interpreter with the compiled code loaded (about 260 MB), and a pool forks all of them at
#: its start (``-j 100000`` forked until killed, issue 25)
JOBS_PER_CPU = 4


def jobs_limit(value: int | None) -> int | None:
    """A Typer callback for ``--jobs``: at most :data:`JOBS_PER_CPU` workers per CPU."""
    from robotfb.sim.precompile import cpus

    if value is not None and value > JOBS_PER_CPU * cpus():
        raise typer.BadParameter(
            f"{value} worker processes on {cpus()} CPUs: at most {JOBS_PER_CPU * cpus()} "
            f"({JOBS_PER_CPU} per CPU)"
        )
    return value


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
    _debug["on"] = debug


@dataclass(frozen=True)
class Scenario:
    """The scenario options a command was given (None: not given), by their parameter names.

    Every option but ``--config`` is sugar for a configuration key
    (:data:`robotfb.cli.overrides.FLAG_KEYS`); ``sets`` are the ``--set KEY=VALUE`` items.
    """

    config: Path | None = None
    robot: str | None = None
    observer: str | None = None
    controller: str | None = None
    trajectory: str | None = None
    dt: float | None = None
    duration: float | None = None
    counts: int | None = None
    noise: float | None = None
    seed: int | None = None
    delay: int | None = None
    torque_limit: float | None = None
    q0: str | None = None
    sets: list[str] | None = None

    def data(self) -> tuple[dict[str, Any], Origins]:
        """The configuration dict (the file, the flags on top, the ``--set`` values last) and
        where its values came from (:func:`robotfb.cli.overrides.layer`)."""
        from robotfb.cli.overrides import given, layer
        from robotfb.tomlfile import read_toml

        source = str(self.config) if self.config is not None else None
        items = given({f.name: getattr(self, f.name) for f in fields(self)}, self.sets)
        data = read_toml(self.config) if self.config is not None else {}
        return layer(data, source, items)

    def load(self) -> tuple[Any, Origins]:
        """The validated run configuration and its origins (errors name the origin)."""
        from robotfb.config import parse_config

        data, origins = self.data()
        return parse_config(data, origins), origins


#: the optional positional CONFIG argument of ``scenario_command(config_argument=True)``
ConfigArg = Annotated[
    Path | None,
    typer.Argument(
        metavar="CONFIG",
        help="TOML run configuration (as --config; default: the paper's scenario).",
    ),
]


def _with_argument(scenario: Scenario, config_file: Path | None) -> Scenario:
    """``scenario`` with the positional CONFIG as its ``--config`` (given at most once)."""
    if config_file is None:
        return scenario
    if scenario.config is not None:
        with _user_errors():
            raise RobotfbError("give the configuration once: as CONFIG or as --config")
    return dataclasses.replace(scenario, config=config_file)


def scenario_command(
    name: str | None = None,
    omit: tuple[str, ...] = (),
    config_argument: bool = False,
    on: typer.Typer | None = None,
    **kwargs: Any,
) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """Register a command that runs a scenario: it takes every scenario option (the fields of
    :class:`Scenario`, declared once in :data:`SCENARIO_OPTIONS`) after its own, but those in
    ``omit``, and receives them as its parameter ``scenario: Scenario``.

    With ``config_argument`` the command also takes the configuration file as an optional first
    argument CONFIG (:data:`ConfigArg`), the same as ``--config`` (giving both is an error).
    ``on`` is the Typer app (default :data:`app`); ``kwargs`` go to its ``command``. A new
    command declares only the options it adds.
    """

    def register(func: Callable[..., Any]) -> Callable[..., Any]:
        sig = inspect.signature(func, eval_str=True)
        own = [p for p in sig.parameters.values() if p.name != "scenario"]
        taken = {p.name for p in own}
        names = [n for n in SCENARIO_OPTIONS if n not in omit]
        clash = sorted(taken & {*names, *(["config_file"] if config_argument else [])})
        if clash:
            raise TypeError(f"{func.__name__}: parameters {clash} are scenario options")
        extra = [
            inspect.Parameter(n, inspect.Parameter.KEYWORD_ONLY, default=None,
                              annotation=SCENARIO_OPTIONS[n])
            for n in names
        ]  # fmt: skip
        first = [
            inspect.Parameter("config_file", inspect.Parameter.KEYWORD_ONLY, default=None,
                              annotation=ConfigArg)
        ] if config_argument else []  # fmt: skip

        @functools.wraps(func)
        def command(**values: Any) -> Any:
            scenario = Scenario(**{n: values.pop(n) for n in names})
            if config_argument:
                scenario = _with_argument(scenario, values.pop("config_file"))
            return func(scenario=scenario, **values)

        params = first + [p.replace(kind=inspect.Parameter.KEYWORD_ONLY) for p in own] + extra
        command.__signature__ = sig.replace(parameters=params)  # type: ignore[attr-defined]
        command.__annotations__ = {p.name: p.annotation for p in params}
        del command.__wrapped__  # type: ignore[attr-defined]
        (app if on is None else on).command(name, **kwargs)(command)
        return func

    return register


def sample_seed_option(what: str) -> Any:
    """The ``--sample-seed`` option of a command that samples (``what``: what it samples):
    one declaration of the flag and its range, an int64 seed >= 0."""
    help_ = f"Seed of {what} (--seed is the scenario's sensor noise seed)."
    return Annotated[int, typer.Option("--sample-seed", min=0, max=2**63 - 1, help=help_)]


def effort_option(flag: str, help: str) -> Any:
    """A float option scaling check-gains' work budgets (its ``--effort``; ``flag`` of a
    command that runs check-gains): one declaration of the range, 0.01 to 100, no NaN."""
    return Annotated[
        float | None, typer.Option(flag, min=0.01, max=100, callback=not_nan, help=help)
    ]


#: ``--dpi`` of every command that draws figures: one declaration of its range
DpiOpt = Annotated[
    int,
    typer.Option("--dpi", min=10, max=DPI_MAX, help="Resolution of .png figures, dots per inch."),
]

JsonOpt = Annotated[
    bool,
    typer.Option(
        "--json",
        callback=json_option,
        help="Print settings and metrics as JSON (only JSON on stdout).",
    ),
]

#: the option of each field of :class:`Scenario` (the option's type is the field's)
_SCENARIO_FLAGS: dict[str, Any] = {
    "config": typer.Option("--config", "-c", help="TOML run configuration (see examples/)."),
    "robot": typer.Option(
        "--robot",
        "-r",
        help="Robot name (robotfb robots) or urdf:PATH.",
        show_default="planar2",
        autocompletion=complete_robot,
    ),
    "observer": typer.Option(
        "--observer",
        "-o",
        help="Observer name (robotfb observers).",
        show_default="model-free",
        autocompletion=complete_observer,
    ),
    "controller": typer.Option(
        "--controller",
        help="Controller name (robotfb controllers).",
        show_default="paper",
        autocompletion=complete_controller,
    ),
    "trajectory": typer.Option(
        "--trajectory",
        "-t",
        help="Trajectory name (robotfb trajectories).",
        show_default="paper; URDF robots: circle",
        autocompletion=complete_trajectory,
    ),
    "dt": typer.Option("--dt", help="Control sample period, s.", show_default="0.001"),
    "duration": typer.Option(
        "--duration", help="Simulated time, s.", show_default="60; URDF robots: 20"
    ),
    "counts": typer.Option(
        "--counts", help="Encoder counts per revolution (quantization).", show_default="ideal"
    ),
    "noise": typer.Option(
        "--noise", help="Gaussian noise std on the encoder reading, rad.", show_default="0"
    ),
    "seed": typer.Option("--seed", help="Seed of the sensor noise.", show_default="0"),
    "delay": typer.Option("--delay", help="Measurement delay, whole samples.", show_default="0"),
    "torque_limit": typer.Option(
        "--torque-limit", help="Torque saturation, N m (every joint).", show_default="none"
    ),
    "q0": typer.Option(
        "--q0",
        metavar="Q1,Q2,...",
        help="Initial joint positions, rad, comma-separated ([initial] q0).",
        show_default="the robot's default",
    ),
    "sets": typer.Option(
        "--set",
        "-s",
        metavar="KEY=VALUE",
        help="KEY=VALUE for any configuration key, dotted (repeatable), e.g. "
        "--set gains.Ko1=60 --set robot.frame=tool0; VALUE is a TOML value or a string.",
        show_default=False,
    ),
}

#: the scenario options of every command that runs a scenario, by parameter name
SCENARIO_OPTIONS: dict[str, Any] = {
    name: Annotated[kind, _SCENARIO_FLAGS[name]]  # type: ignore[valid-type]
    for name, kind in get_type_hints(Scenario).items()
}
