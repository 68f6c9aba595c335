"""``robotfb plot RUN.npz --plot FIG``: draw the figures of a saved run again."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from robotfb.cli.common import DpiOpt, _user_errors, app
from robotfb.errors import RobotfbError

#: the most samples ``robotfb plot`` draws of a series (more: every k-th sample, the first
#: included; the file is read a block at a time, not whole); a figure cannot show more
PLOT_MAX_ROWS = 200_000


@app.command("plot")
def plot_cmd(
    run: Annotated[
        Path, typer.Argument(help="A run saved by simulate --save (.npz, .csv or .parquet).")
    ],
    plot: Annotated[
        Path, typer.Option("--plot", "-p", help="The figure file: .png, .svg or .pdf.")
    ],
    dpi: DpiOpt = 110,
) -> None:
    """Re-plot a saved run (the figures of simulate --plot) without simulating again."""
    with _user_errors():
        from robotfb.cli.outputs import check_apart, check_input, check_plot
        from robotfb.cli.simulate import PLOT_SUFFIXES
        from robotfb.runfile import read_run, written_files

        check_plot(plot, PLOT_SUFFIXES)
        check_input(run, "saved run")
        check_apart({"--plot": plot}, written_files(run))
        try:
            res, stride, total = read_run(run, PLOT_MAX_ROWS)
        except OSError as exc:
            raise RobotfbError(f"{run}: cannot be read ({exc.strerror or exc})") from None
        except ValueError as exc:
            raise RobotfbError(str(exc)) from None
        if stride > 1:
            typer.echo(f"{run}: {total} samples, plotting every {stride}th ({len(res.t)})")
        try:
            written = res.plot(plot, dpi=dpi)
        except (OSError, ValueError, RuntimeError) as exc:
            reason = getattr(exc, "strerror", None) or str(exc).strip().splitlines()[0]
            typer.echo(f"error: --plot {plot}: could not be written ({reason})", err=True)
            raise typer.Exit(1) from None
        typer.echo(f"wrote {written}")
