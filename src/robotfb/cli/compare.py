"""``robotfb compare``: velocity observers side by side on one scenario."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from robotfb.cli.common import (
    DpiOpt,
    JsonOpt,
    Scenario,
    _user_errors,
    complete_observer,
    print_errors,
    scenario_command,
)
from robotfb.cli.outputs import Outputs, check_apart, check_plot, read_paths
from robotfb.errors import RobotfbError, UnknownNameError


def complete_format(incomplete: str) -> list[str]:
    """Shell completion of ``--format``."""
    from robotfb.analysis.compare_format import FORMATS

    return [f for f in FORMATS if f.startswith(incomplete)]


def preflight(cfg: object, names: list[str], source: str | None) -> None:
    """Invalid input fails before any run (exit 2): the baseline's scenario must build (a
    singular q0 is the scenario's fault, not an observer's), and every observer's options
    (``[observers.NAME]``) must validate. An observer that refuses the scenario when it is
    built (e.g. a sample period it cannot run at) is still reported as a "not run" row."""
    from robotfb import registry
    from robotfb.analysis.compare import BASELINE, observer_config
    from robotfb.sim.build import _options, build

    build(observer_config(cfg, BASELINE), source)  # type: ignore[arg-type]
    for name in dict.fromkeys(names):
        ocfg = observer_config(cfg, name)  # type: ignore[arg-type]
        cls = registry.observers.load(name)
        where = "observer" if name == cfg.observer.name else f"observers -> {name}"  # type: ignore[attr-defined]
        _options(cls, ocfg.observer, where, source)


@scenario_command(omit=("observer", "controller"))
def compare(
    scenario: Scenario,
    observer: Annotated[
        list[str] | None,
        typer.Option(
            "--observer",
            "-o",
            help="Observer to compare with the baseline (repeat); the scenario's observer is "
            "each row's.",
            autocompletion=complete_observer,
        ),
    ] = None,
    controller: Annotated[
        list[str] | None,
        typer.Option(
            "--controller",
            help="Controller to compare (repeat; robotfb controllers); the paper's comes first. "
            "With --observer too: every controller x observer, and a two-way table.",
        ),
    ] = None,
    all_observers: Annotated[
        bool, typer.Option("--all", help="Compare every registered observer.")
    ] = False,
    seeds: Annotated[
        int,
        typer.Option(
            "--seeds",
            min=1,
            max=100_000,  # as sweep's --seeds: 1e8 seeds ran until killed (issue 25)
            help="Noisy runs per observer (mean, std).",
        ),
    ] = 1,
    fmt: Annotated[
        str,
        typer.Option(
            "--format",
            "-f",
            help="Output: table (80 columns, headline metrics), markdown, csv or json "
            "(every metric with its std over the seeds).",
            autocompletion=complete_format,
        ),
    ] = "table",
    json_out: JsonOpt = False,
    plot: Annotated[
        Path | None,
        typer.Option(
            "--plot", help="|e(t)| and |qh' - q'| of every observer, FILE.png, .svg or .pdf."
        ),
    ] = None,
    dpi: DpiOpt = 110,
) -> None:
    """Compare velocity observers with the paper's model-free observer on one scenario.

    Rows: model-free (the baseline) first, then the observers in the order given (--all:
    alphabetical).
    """
    with _user_errors():
        from robotfb.cli.flags import echo_json, given, json_mode, only_with

        only_with("--plot", plot is not None, "dpi")
        from robotfb import registry
        from robotfb.analysis.compare import compare as run_compare
        from robotfb.analysis.compare import plot_compare
        from robotfb.analysis.compare_format import FORMATS
        from robotfb.cli.simulate import PLOT_SUFFIXES
        from robotfb.report import to_json

        if plot is not None:
            check_plot(plot, PLOT_SUFFIXES)
        if fmt not in FORMATS:
            raise RobotfbError(f"--format {fmt}: must be one of {', '.join(FORMATS)}")
        if json_out and fmt != "json" and given("fmt"):
            raise RobotfbError(f"--json and --format {fmt}: give one of them")
        if json_out:
            fmt = "json"
        json_mode(fmt == "json")  # --format json too: stdout is the document alone
        names = list(observer or [])
        if all_observers and names:
            raise RobotfbError(
                "--all and --observer cannot be combined (--all compares every registered "
                "observer; name the ones to compare with --observer instead)"
            )
        ctls = list(controller) if controller else None
        if not all_observers and not names and not ctls:
            raise RobotfbError(
                "compare needs --observer NAME (repeatable) or --all: the observers to compare "
                "with the model-free baseline (or --controller NAME: controllers to compare)"
            )
        if all_observers:
            names = registry.observers.names()
        for name in names:
            try:
                registry.observers.load(name)  # unknown names fail before any run
            except UnknownNameError as exc:
                raise UnknownNameError(f"--observer: {exc}") from None
        for name in ctls or []:
            try:
                registry.controllers.load(name)
            except UnknownNameError as exc:
                raise UnknownNameError(f"--controller: {exc}") from None
        # --observer names the compared observers, not the scenario's
        cfg, source = scenario.load()
        check_apart({"--plot": plot}, read_paths(cfg.model_dump(), scenario.config))
        preflight(cfg, names, source)
        if ctls:
            preflight_controllers(cfg, ctls, source)
        from robotfb.analysis.compare import pairs
        from robotfb.cli.progress import bar

        total = len(pairs(cfg, names, ctls)) * seeds
        done = [0]

        def advance(name: str, i: int) -> None:
            done[0] += 1
            update(done[0], f"comparing: {name} done ({done[0]}/{total} runs)")

        from robotfb.cli.sweep import exit_interrupted, interruptible

        with (
            interruptible() as stop,
            bar("comparing (a first run compiles the fast path)", total, fmt == "table") as update,
        ):
            rows = run_compare(
                cfg, names, seeds=seeds, source=source, progress=advance, controllers=ctls,
                stop=stop,
            )  # fmt: skip
        interrupted = stop()
        files = Outputs()
        if plot is not None:
            files.write("--plot", plot, lambda: plot_compare(rows, str(plot), dpi=dpi))
        written = files.written
        if fmt == "json":
            echo_json(
                to_json(
                    {
                        "observers": [r.summary() for r in rows],
                        "settings": {_key(r): r.settings for r in rows},
                        "runs": {_key(r): r.runs for r in rows},
                        "sensing": cfg.sensing.model_dump(),
                        "files": written,
                    }
                )
            )
        else:
            from robotfb.analysis import compare_format as cf

            summaries = [r.summary() for r in rows]
            sn = cfg.sensing
            caption = (
                f"{cfg.robot.name} / {cfg.trajectory.name}; dt {cfg.simulation.dt:g} s, "
                f"{cfg.simulation.duration:g} s; counts/rev {sn.counts_per_rev or 'ideal'}, "
                f"noise {sn.noise_std:g} rad, delay {sn.delay}, seed {sn.seed}"
                f"{f' (+{seeds - 1})' if seeds > 1 else ''}; torque limit "
                f"{cfg.actuation.torque_limit or 'none'}"
            )
            if fmt == "table":
                what = "Observers" if ctls is None else "Controllers x observers"
                title = f"{what} on {cfg.robot.name} / {cfg.trajectory.name}"
                text = cf.table(summaries, caption, seeds, title)
            elif fmt == "markdown":
                text = cf.markdown(summaries, caption, seeds)
            else:
                text = cf.to_csv(summaries)
            typer.echo(text.rstrip("\n"))
            for f in written:
                (typer.echo if fmt != "csv" else _err_echo)(f"wrote {f}")
        if files.failed:
            print_errors("\n".join(files.failed))
            raise typer.Exit(1)
        if interrupted:
            typer.echo(
                f"interrupted: {done[0]} of {total} runs done (their rows are above; observers "
                "not reached are not shown)",
                err=True,
            )
            exit_interrupted()


def preflight_controllers(cfg: object, names: list[str], source: str | None) -> None:
    """Every compared controller's options (``[controllers.NAME]``) validate before any run."""
    from robotfb import registry
    from robotfb.analysis.compare import controller_config
    from robotfb.sim.build import _options

    for name in dict.fromkeys(names):
        ccfg = controller_config(cfg, name)  # type: ignore[arg-type]
        cls = registry.controllers.load(name)
        own = name == cfg.controller.name  # type: ignore[attr-defined]
        _options(cls, ccfg.controller, "controller" if own else f"controllers -> {name}", source)


def _key(row: object) -> str:
    """A row's key in the JSON: its observer, or ``controller / observer``."""
    c = getattr(row, "controller", None)
    return row.name if c is None else f"{c} / {row.name}"  # type: ignore[attr-defined]


def _err_echo(text: str) -> None:
    typer.echo(text, err=True)
