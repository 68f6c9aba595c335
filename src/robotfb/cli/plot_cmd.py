"""``robotfb plot RUN.npz --plot FIG``: draw the figures of a saved run again."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from robotfb.cli.common import _user_errors, app
from robotfb.errors import RobotfbError


@app.command("plot")
def plot_cmd(
    run: Annotated[
        Path, typer.Argument(help="A run saved by simulate --save (.npz, .csv or .parquet).")
    ],
    plot: Annotated[
        Path, typer.Option("--plot", "-p", help="The figure file: .png, .svg or .pdf.")
    ],
    dpi: Annotated[int, typer.Option("--dpi", min=10, help="Resolution of .png figures.")] = 110,
) -> None:
    """Re-plot a saved run (the figures of simulate --plot) without simulating again."""
    with _user_errors():
        from robotfb.cli.outputs import check_output
        from robotfb.cli.simulate import PLOT_SUFFIXES
        from robotfb.sim.result import SimResult

        check_output(plot, "--plot", PLOT_SUFFIXES)
        if not run.is_file():
            raise RobotfbError(f"{run}: no such saved run")
        try:
            res = SimResult.load(run)
        except ValueError as exc:
            raise RobotfbError(str(exc)) from None
        typer.echo(f"wrote {res.plot(plot, dpi=dpi)}")
