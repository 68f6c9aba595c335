"""``robotfb animate RUN.npz -o run.html``: the 3-D view of a saved run."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from robotfb.cli.common import _user_errors, app
from robotfb.errors import RobotfbError

HTML_SUFFIXES = (".html", ".htm")


def load_run(run: Path) -> object:
    """A run saved by ``simulate --save``; a missing or unreadable file is an input error."""
    from robotfb.cli.outputs import check_input
    from robotfb.sim.result import SimResult

    check_input(run, "saved run")
    try:
        return SimResult.load(run)
    except (ValueError, KeyError, OSError) as exc:
        said = str(exc)
        raise RobotfbError(
            said if "not a saved run" in said else f"{run}: not a saved run ({said})"
        ) from None


def describe(path: Path, size: int) -> str:
    """``wrote PATH (1.9 MB)``."""
    return f"wrote {path} ({size / 1e6:.1f} MB)"


@app.command("animate")
def animate_cmd(
    run: Annotated[Path, typer.Argument(help="A run saved by simulate --save (.npz or .csv).")],
    out: Annotated[Path, typer.Option("--out", "-o", help="The 3-D view: FILE.html.")],
    fps: Annotated[
        float,
        typer.Option("--fps", min=1.0, max=240.0, help="Frames per second of simulated time."),
    ] = 50.0,
) -> None:
    """Write a self-contained 3-D view of a saved run (works offline): the robot from its URDF's
    visual meshes, the desired path, the end-effector's trace, real-time playback, a slider."""
    with _user_errors():
        from robotfb.cli.outputs import check_output
        from robotfb.view.animation import write

        check_output(out, "--out", HTML_SUFFIXES)
        from robotfb.cli.outputs import check_apart
        from robotfb.runfile import written_files

        check_apart({"--out": out}, written_files(run))
        res = load_run(run)
        try:
            path, size = write(res, out, fps=fps)
        except ValueError as exc:
            raise RobotfbError(f"{run}: {exc}") from None
        except RobotfbError as exc:  # rebuilding the robot of the run (a URDF moved since)
            if str(exc).startswith(str(run)):
                raise
            err = RobotfbError(f"{run}: the robot of its configuration: {exc}")
            err.exit_code = getattr(exc, "exit_code", 2)  # type: ignore[attr-defined]
            raise err from None
        typer.echo(describe(path, size))
