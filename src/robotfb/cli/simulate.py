"""``robotfb simulate``: one closed-loop run."""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated

import typer

from robotfb.cli.common import (
    DpiOpt,
    JsonOpt,
    Scenario,
    _console,
    _user_errors,
    print_errors,
    scenario_command,
)
from robotfb.cli.outputs import (
    Outputs,
    check_apart,
    check_output,
    check_plot,
    quantization_hint,
    read_paths,
)

PLOT_SUFFIXES = (".png", ".svg", ".pdf")


def print_differences(con: object, cfg: object, notes: dict[str, str]) -> None:
    """The few values of ``cfg`` that differ from the paper's scenario (``--settings`` shows
    every setting)."""
    from rich.table import Table
    from rich.text import Text

    from robotfb.config_toml import differences

    diff = differences(cfg)
    if not diff:
        con.print("settings: the paper's Section V scenario (--settings shows every value)")
        return
    table = Table(
        title="Differs from the paper's scenario (--settings: every value)",
        header_style="bold",
        title_justify="left",
    )
    table.add_column("key")
    table.add_column("value", overflow="fold")
    for key, val in diff:
        if isinstance(val, list):
            items = (f"{x:.4g}" if isinstance(x, float) else str(x) for x in val)
            text = f"[{', '.join(items)}]"
        else:
            text = f"{val:.6g}" if isinstance(val, float) else str(val)
        table.add_row(Text(key), Text(text))  # Text: "[]" is not rich markup
    con.print(table)
    for key, note in notes.items():
        if key not in ("warning", "if the run stops"):
            con.print(f"  {key}: {note}", markup=False, highlight=False, soft_wrap=True)


@contextmanager
def keep_on_ctrl_c() -> Iterator[None]:
    """Ctrl-C inside raises KeyboardInterrupt, so that the engine ends the run between two of
    its chunks and returns the series so far (``stop_cause = "interrupted at t = ..."``), which
    is then saved and drawn as asked; a Ctrl-C before the loop (building, compiling) exits 130
    at once. Outside, a second Ctrl-C exits 130 at once (:func:`robotfb.cli._interrupted`)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    except KeyboardInterrupt:
        signal.signal(signal.SIGINT, old)
        typer.echo("interrupted while preparing: nothing was run", err=True)
        from robotfb.cli.sweep import exit_interrupted

        exit_interrupted()
    finally:
        signal.signal(signal.SIGINT, old)


@scenario_command()
def simulate(
    scenario: Scenario,
    json_out: JsonOpt = False,
    save: Annotated[
        Path | None,
        typer.Option(
            "--save",
            help="Write the time series to FILE.csv (+ FILE.json), .npz or .parquet.",
        ),
    ] = None,
    plot: Annotated[
        Path | None,
        typer.Option("--plot", help="Draw the paper's Figs. 1-4 into FILE.png, .svg or .pdf."),
    ] = None,
    dpi: DpiOpt = 110,
    animate: Annotated[
        Path | None,
        typer.Option("--animate", help="Write the run's 3-D view to FILE.html (robotfb animate)."),
    ] = None,
    settings: Annotated[
        bool, typer.Option("--settings", help="Print every setting of the run (a long table).")
    ] = False,
    quiet: Annotated[
        bool, typer.Option("--quiet", "-q", help="Print nothing but errors and a stopped run.")
    ] = False,
) -> None:
    """Simulate the closed loop (default: the paper's Section V scenario on planar2).

    Prints the metrics, then the values that differ from the paper (--settings: all of them).
    """
    with _user_errors():
        from robotfb.cli.flags import echo_json, only_with

        only_with("--plot", plot is not None, "dpi")
        from robotfb.cli.progress import bar, compile_pending
        from robotfb.report import metrics_table, settings_table, to_json
        from robotfb.runfile import SUFFIXES, written_files
        from robotfb.sim.build import build
        from robotfb.sim.simulate import run

        if save is not None:
            check_output(save, "--save", SUFFIXES)
            for also in written_files(save)[1:]:  # a .csv's .json sidecar: written too
                check_output(also, f"--save {save}: its sidecar", (also.suffix.lower(),))
        if plot is not None:
            check_plot(plot, PLOT_SUFFIXES)
        if animate is not None:
            check_output(animate, "--animate", (".html", ".htm"))
        cfg, source = scenario.load()
        check_apart(
            {"--save": save, "--plot": plot, "--animate": animate},
            read_paths(cfg.model_dump(), scenario.config),
        )
        setup = build(cfg, source)
        err = _console(stderr=True)
        warning = setup.defaults.get("warning")
        if warning and not json_out:
            err.print(f"warning: {warning}", markup=False, soft_wrap=True)
        label = (
            "compiling the fast path (first run only; cached for later runs)"
            if compile_pending(setup)
            else f"simulating {setup.config.simulation.duration:g} s"
        )
        with bar(label, 1.0, enabled=not (json_out or quiet)) as update, keep_on_ctrl_c():
            res = run(setup, progress=lambda f: update(f))
        interrupted = (res.stop_cause or "").startswith("interrupted at t = ")
        metrics = res.metrics()
        files = Outputs()
        if save is not None:
            files.write("--save", save, lambda: written_files(res.save(save)))
        if plot is not None:
            from robotfb.plots import plot_run

            files.write("--plot", plot, lambda: plot_run(res, plot, dpi=dpi))
        if animate is not None:
            from robotfb.view.animation import write as write_view

            files.write("--animate", animate, lambda: write_view(res, animate)[0])
        written = files.written
        if json_out:
            doc = {"settings": res.settings, "metrics": metrics, "files": written}
            if files.failed:
                doc["failed_files"] = files.failed
            echo_json(to_json(doc))
        elif not quiet:
            out = _console()
            st = res.settings
            out.print(
                f"robot {st.get('robot')}, observer {st.get('observer')}, trajectory "
                f"{st.get('trajectory')}, dt = {res.dt:g} s",
                markup=False,
                soft_wrap=True,
            )
            out.print(metrics_table(metrics, "Metrics"))
            if settings:
                out.print(settings_table(res.settings, "Settings"))
            else:
                print_differences(out, setup.config, setup.defaults)
            for f in written:
                out.print(f"wrote {f}")
        if files.failed:
            print_errors("\n".join(files.failed))
        if interrupted and not files.failed:
            from robotfb.cli.sweep import exit_interrupted

            kept = f" (the series so far is in {', '.join(written)})" if written else ""
            err.print(f"{res.stop_cause} by Ctrl-C{kept}", markup=False, soft_wrap=True)
            exit_interrupted()
        if not res.completed:
            from rich.text import Text

            cause = res.stop_cause or ""
            why = warning or setup.defaults.get("if the run stops")
            if why:
                cause += f" (likely why: {why})"
            err.print(
                Text.assemble((f"run stopped at t = {res.stop_time:.6g} s:", "red"), " ", cause),
                soft_wrap=True,
            )
            hint = quantization_hint(setup, res)
            if hint:
                err.print(hint, soft_wrap=True)
        if not res.completed or files.failed:
            raise typer.Exit(1)
