"""``robotfb simulate``: one closed-loop run."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from robotfb.cli.common import (
    ConfigOpt,
    CountsOpt,
    DelayOpt,
    DtOpt,
    DurOpt,
    JsonOpt,
    NoiseOpt,
    ObserverOpt,
    RobotOpt,
    SeedOpt,
    TorqueOpt,
    TrajOpt,
    _console,
    _scenario,
    _user_errors,
    app,
    print_errors,
)
from robotfb.cli.outputs import Outputs, check_output, quantization_hint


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

        if save is not None:
            check_output(save, "--save", (".csv", ".npz"))
        if plot is not None:
            check_output(plot, "--plot", (".png",))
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
        files = Outputs()
        if save is not None:
            files.write("--save", save, lambda: res.save(save))
        if plot is not None:
            from robotfb.plots import plot_run

            files.write("--plot", plot, lambda: plot_run(res, plot))
        written = files.written
        if json_out:
            doc = {"settings": res.settings, "metrics": metrics, "files": written}
            if files.failed:
                doc["failed_files"] = files.failed
            typer.echo(to_json(doc))
        else:
            out = _console()
            out.print(settings_table(res.settings, "Settings"))
            out.print(metrics_table(metrics, "Metrics"))
            for f in written:
                out.print(f"wrote {f}")
        if files.failed:
            print_errors("\n".join(files.failed))
        if not res.completed:
            from rich.text import Text

            err.print(
                Text.assemble(
                    (f"run stopped at t = {res.stop_time:.6g} s:", "red"), " ", res.stop_cause or ""
                ),
                soft_wrap=True,
            )
            hint = quantization_hint(setup, res)
            if hint:
                err.print(hint, soft_wrap=True)
        if not res.completed or files.failed:
            raise typer.Exit(1)
