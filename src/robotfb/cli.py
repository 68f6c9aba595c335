"""The ``robotfb`` command line: thin Typer commands over the library's plain functions.

Known errors (bad configuration, unknown names, unreadable files) print one red line on stderr
and exit with code 2; ``robotfb --debug ...`` shows the traceback instead. A run stopped by a
stop rule exits with code 1 after its results are summarised and saved.
"""

from __future__ import annotations

import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any

import typer

from robotfb.errors import RobotfbError

app = typer.Typer(
    name="robotfb",
    help="Output-feedback task-space tracking of robot manipulators "
    "(model-free velocity observer (24)-(25) + controller (37)).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    # plain click help: rich's help formatter costs ~0.25 s of imports on every --help
    rich_markup_mode=None,
)

_state = {"debug": False}


def _console(stderr: bool = False) -> Any:
    from rich.console import Console

    return Console(stderr=stderr, highlight=False)


@contextmanager
def _user_errors() -> Iterator[None]:
    """Turn known errors into one red line and exit code 2 (traceback with --debug)."""
    try:
        yield
    except RobotfbError as exc:
        if _state["debug"]:
            raise
        from rich.text import Text

        err = _console(stderr=True)
        for line in str(exc).splitlines() or [type(exc).__name__]:
            err.print(Text.assemble(("error:", "red"), " ", line), soft_wrap=True)
        raise typer.Exit(2) from None


@app.callback()
def _root(
    debug: Annotated[
        bool, typer.Option("--debug", help="Show tracebacks instead of one-line errors.")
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
        if key == "robot" and sep:  # --robot urdf:PATH
            out[key] = {"name": plugin, "path": arg}
        elif base.get(key, {}).get("name") != name:
            out[key] = {"name": name}
    sim: dict[str, Any] = {}
    if dt is not None:
        sim["dt"] = dt
    if duration is not None:
        sim["duration"] = duration
    if sim:
        out["simulation"] = sim
    return out


def _load(config: Path | None, overrides_fn: Any) -> tuple[Any, str | None]:
    from robotfb.config import deep_merge, parse_config, read_toml

    data = read_toml(config) if config is not None else {}
    over = overrides_fn(data)
    merged = deep_merge(data, over)
    # a replaced section must not keep the file's options for another plugin
    for key in over:
        if key in ("robot", "observer", "trajectory"):
            merged[key] = over[key]
    source = str(config) if config is not None else None
    return parse_config(merged, source), source


def _scenario(
    config: Path | None,
    robot: str | None,
    observer: str | None,
    trajectory: str | None,
    dt: float | None,
    duration: float | None,
    counts: int | None,
    noise: float | None,
    seed: int | None,
    delay: int | None,
    torque_limit: float | None,
) -> tuple[Any, str | None]:
    """The run configuration of a command: the file (if any) with the options on top."""
    sensing = {"counts_per_rev": counts, "noise_std": noise, "seed": seed, "delay": delay}
    return _load(
        config,
        lambda base: _overrides(
            robot, observer, trajectory, dt, duration, base, sensing, torque_limit
        ),
    )


ConfigOpt = Annotated[
    Path | None, typer.Option("--config", "-c", help="TOML run configuration (see examples/).")
]
RobotOpt = Annotated[
    str | None,
    typer.Option(
        "--robot", "-r", help="Robot name (robotfb robots) or urdf:PATH. Default planar2."
    ),
]
ObserverOpt = Annotated[
    str | None,
    typer.Option("--observer", "-o", help="Observer name (robotfb observers). Default model-free."),
]
TrajOpt = Annotated[
    str | None, typer.Option("--trajectory", "-t", help="Trajectory name. Default paper.")
]
DtOpt = Annotated[
    float | None, typer.Option("--dt", help="Control sample period, s. Default 0.001.")
]
DurOpt = Annotated[float | None, typer.Option("--duration", help="Simulated time, s. Default 60.")]
CountsOpt = Annotated[
    int | None, typer.Option("--counts", help="Encoder counts per revolution (quantization).")
]
NoiseOpt = Annotated[
    float | None, typer.Option("--noise", help="Gaussian noise std on the encoder reading, rad.")
]
SeedOpt = Annotated[int | None, typer.Option("--seed", help="Seed of the sensor noise.")]
DelayOpt = Annotated[int | None, typer.Option("--delay", help="Measurement delay, whole samples.")]
TorqueOpt = Annotated[
    float | None, typer.Option("--torque-limit", help="Torque saturation, N m (every joint).")
]
JsonOpt = Annotated[
    bool, typer.Option("--json", help="Print settings and metrics as JSON (only JSON on stdout).")
]


@app.command()
def simulate(
    config: ConfigOpt = None,
    robot: RobotOpt = None,
    observer: ObserverOpt = None,
    trajectory: TrajOpt = None,
    dt: DtOpt = None,
    duration: DurOpt = None,
    counts: CountsOpt = None,
    noise: NoiseOpt = None,
    seed: SeedOpt = None,
    delay: DelayOpt = None,
    torque_limit: TorqueOpt = None,
    json_out: JsonOpt = False,
    save: Annotated[
        Path | None, typer.Option("--save", help="Write the time series to FILE.csv or FILE.npz.")
    ] = None,
    plot: Annotated[
        Path | None, typer.Option("--plot", help="Draw the paper's Figs. 1-4 into FILE.png.")
    ] = None,
) -> None:
    """Simulate the closed loop (default: the paper's Section V scenario on planar2)."""
    with _user_errors():
        from robotfb.report import metrics_table, settings_table, to_json
        from robotfb.sim.build import build
        from robotfb.sim.simulate import run

        if save is not None and save.suffix.lower() not in (".csv", ".npz"):
            raise RobotfbError(f"--save {save}: the file must end in .csv or .npz")
        if plot is not None and plot.suffix.lower() != ".png":
            raise RobotfbError(f"--plot {plot}: the file must end in .png")
        cfg, source = _scenario(
            config,
            robot,
            observer,
            trajectory,
            dt,
            duration,
            counts,
            noise,
            seed,
            delay,
            torque_limit,
        )
        setup = build(cfg, source)
        err = _console(stderr=True)
        if not json_out and err.is_terminal:
            from rich.progress import Progress

            with Progress(console=err, transient=True) as bar:
                # a first run on a machine also compiles the fast path (5-20 s, cached)
                task = bar.add_task("simulating (the first run compiles the fast path)", total=1.0)
                res = run(setup, progress=lambda f: bar.update(task, completed=f))
        else:
            res = run(setup)
        metrics = res.metrics()
        written = []
        if save is not None:
            written.append(str(res.save(save)))
        if plot is not None:
            from robotfb.plots import plot_run

            written.append(str(plot_run(res, plot)))
        if json_out:
            typer.echo(to_json({"settings": res.settings, "metrics": metrics, "files": written}))
        else:
            out = _console()
            out.print(settings_table(res.settings, "Settings"))
            out.print(metrics_table(metrics, "Metrics"))
            for f in written:
                out.print(f"wrote {f}")
        if not res.completed:
            from rich.text import Text

            err.print(
                Text.assemble(
                    (f"run stopped at t = {res.stop_time:.6g} s:", "red"), " ", res.stop_cause or ""
                ),
                soft_wrap=True,
            )
            raise typer.Exit(1)


@app.command("check-gains")
def check_gains_cmd(
    config: Annotated[
        Path | None, typer.Argument(help="TOML run configuration (default: the paper's scenario).")
    ] = None,
    radius: Annotated[
        float | None, typer.Option("--radius", help="Region radius R (default: from (53)-(54)).")
    ] = None,
    kn: Annotated[
        float | None, typer.Option("--kn", help="Fix the damping constant kn of (58).")
    ] = None,
    samples: Annotated[
        int, typer.Option("--samples", help="Random states for rho_o, rho_c.")
    ] = 2000,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the sampling.")] = 0,
    suggest: Annotated[
        bool,
        typer.Option("--suggest", help="Search the smallest gains that satisfy all conditions."),
    ] = False,
    search_alpha: Annotated[
        bool, typer.Option("--search-alpha", help="With --suggest: search alpha too.")
    ] = False,
    margin: Annotated[
        float, typer.Option("--margin", help="With --suggest: relative margin on every condition.")
    ] = 0.1,
    json_out: JsonOpt = False,
) -> None:
    """Check gains against Theorem 1's sufficient conditions (48), (51), (52), alpha > 1/(2 kn).

    Exit code 0 when every condition holds, 1 when any fails, 2 for an invalid configuration.
    """
    with _user_errors():
        from robotfb.analysis.conditions import check_gains, suggest_gains
        from robotfb.report import gain_check_tables, to_json
        from robotfb.sim.build import build

        if samples < 1:
            raise RobotfbError(f"--samples must be >= 1 (got {samples})")
        if radius is not None and radius <= 0:
            raise RobotfbError(f"--radius must be > 0 (got {radius})")
        if kn is not None and kn <= 0:
            raise RobotfbError(f"--kn must be > 0 (got {kn})")
        if margin < 0:
            raise RobotfbError(f"--margin must be >= 0 (got {margin})")
        cfg, source = _load(config, lambda base: {})
        setup = build(cfg, source)
        try:
            result = check_gains(setup, samples=samples, seed=seed, radius=radius, kn=kn)
            sug = None
            if suggest:
                sug = suggest_gains(
                    setup,
                    margin=margin,
                    search_alpha=search_alpha,
                    samples=samples,
                    seed=seed,
                    radius=radius,
                )
        except ValueError as exc:
            raise RobotfbError(f"{source or 'configuration'}: {exc}") from None
        if json_out:
            out = result.as_dict()
            if sug is not None:
                out["suggestion"] = {
                    "found": sug.found,
                    "note": sug.note,
                    "gains": sug.gains,
                    "toml": sug.toml(),
                    "check": sug.check.as_dict(),
                }
            typer.echo(to_json(out))
        else:
            con = _console()
            for table in gain_check_tables(result):
                con.print(table)
            verdict = (
                "every condition holds"
                if result.holds
                else (
                    "some conditions FAIL (they are sufficient, not necessary: "
                    "simulate to see whether the gains still converge)"
                )
            )
            con.print(f"verdict: {verdict}", markup=False)
            if sug is not None:
                con.print(f"suggestion: {sug.note}", markup=False)
                con.print(sug.toml(), markup=False)
        raise typer.Exit(0 if result.holds else 1)


@app.command()
def compare(
    observer: Annotated[
        list[str] | None,
        typer.Option("--observer", "-o", help="Observer to compare with the baseline (repeat)."),
    ] = None,
    all_observers: Annotated[
        bool, typer.Option("--all", help="Compare every registered observer.")
    ] = False,
    seeds: Annotated[int, typer.Option("--seeds", help="Noisy runs per observer (mean, std).")] = 1,
    config: ConfigOpt = None,
    robot: RobotOpt = None,
    trajectory: TrajOpt = None,
    dt: DtOpt = None,
    duration: DurOpt = None,
    counts: CountsOpt = None,
    noise: NoiseOpt = None,
    seed: SeedOpt = None,
    delay: DelayOpt = None,
    torque_limit: TorqueOpt = None,
    json_out: JsonOpt = False,
    plot: Annotated[
        Path | None, typer.Option("--plot", help="|e(t)| and |qh' - q'| of every observer, PNG.")
    ] = None,
) -> None:
    """Compare velocity observers with the paper's model-free observer on one scenario."""
    with _user_errors():
        from robotfb import registry
        from robotfb.analysis.compare import compare as run_compare
        from robotfb.analysis.compare import plot_compare
        from robotfb.report import compare_table, to_json

        if seeds < 1:
            raise RobotfbError(f"--seeds must be >= 1 (got {seeds})")
        if plot is not None and plot.suffix.lower() != ".png":
            raise RobotfbError(f"--plot {plot}: the file must end in .png")
        names = list(observer or [])
        if all_observers:
            names = registry.observers.names()
        for name in names:
            registry.observers.load(name)  # unknown names fail before any run
        cfg, source = _scenario(
            config,
            robot,
            None,
            trajectory,
            dt,
            duration,
            counts,
            noise,
            seed,
            delay,
            torque_limit,
        )
        err = _console(stderr=True)
        total = (len(set(names) - {"model-free"}) + 1) * seeds
        if not json_out and err.is_terminal:
            from rich.progress import Progress

            with Progress(console=err, transient=True) as bar:
                task = bar.add_task("comparing", total=total)
                rows = run_compare(
                    cfg,
                    names,
                    seeds=seeds,
                    source=source,
                    progress=lambda name, i: bar.advance(task),
                )
        else:
            rows = run_compare(cfg, names, seeds=seeds, source=source)
        written = [plot_compare(rows, str(plot))] if plot is not None else []
        if json_out:
            typer.echo(
                to_json(
                    {
                        "observers": [r.summary() for r in rows],
                        "settings": {r.name: r.settings for r in rows},
                        "runs": {r.name: r.runs for r in rows},
                        "sensing": cfg.sensing.model_dump(),
                        "files": written,
                    }
                )
            )
        else:
            out = _console()
            out.print(compare_table(rows, cfg, seeds))
            for f in written:
                out.print(f"wrote {f}")


def _list(kind: str) -> None:
    from rich.table import Table

    from robotfb import registry

    reg = {
        "robot": registry.robots,
        "observer": registry.observers,
        "trajectory": registry.trajectories,
    }[kind]
    table = Table(title=f"registered {kind}s ({reg.group})", header_style="bold")
    for col in ("name", "package", "description"):
        table.add_column(col, overflow="fold")
    for item in reg.info():
        from rich.text import Text

        desc = (
            Text(item.description)
            if item.error is None
            else Text.assemble(("BROKEN: ", "red"), item.error)
        )
        table.add_row(Text(item.name), Text(item.package), desc)
    _console().print(table)


@app.command()
def robots() -> None:
    """List registered robots (name, source package, description); builds no model."""
    _list("robot")


@app.command()
def observers() -> None:
    """List registered velocity observers."""
    _list("observer")


@app.command()
def trajectories() -> None:
    """List registered desired trajectories."""
    _list("trajectory")


def main() -> None:
    """Console-script entry point."""
    app()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
