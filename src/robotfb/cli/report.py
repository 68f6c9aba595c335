"""``robotfb report RUN.npz|SWEEP.csv|COMPARE.json -o report.html``: one page of results."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from robotfb.cli.common import _user_errors, app
from robotfb.errors import RobotfbError

#: the largest compare --json document ``report`` reads (it is read whole; one is kB), bytes
MAX_JSON_BYTES = 16 * 2**20


@app.command("report")
def report_cmd(
    source: Annotated[
        Path,
        typer.Argument(
            help="A run (simulate --save: .npz, .csv), a sweep (sweep --out: .csv, .parquet) "
            "or a comparison (compare --json > FILE.json)."
        ),
    ],
    out: Annotated[Path, typer.Option("--out", "-o", help="The page: FILE.html.")],
    view: Annotated[
        bool, typer.Option("--view/--no-view", help="Include a run's 3-D view (MBs).")
    ] = True,
) -> None:
    """Write one self-contained HTML page: headline metrics, settings that differ from the
    paper's, figures (inline SVG), the full configuration and, for a run, its 3-D view."""
    with _user_errors():
        from robotfb.cli.animate import HTML_SUFFIXES, describe
        from robotfb.cli.outputs import check_apart, check_input, check_output
        from robotfb.runfile import written_files
        from robotfb.view.report import report

        check_output(out, "--out", HTML_SUFFIXES)
        check_input(source, "file")
        check_apart({"--out": out}, written_files(source))
        if source.suffix.lower() == ".json" and source.stat().st_size > MAX_JSON_BYTES:
            raise RobotfbError(  # a compare --json document is kB; it is read whole
                f"{source}: larger than {MAX_JSON_BYTES} bytes: not a compare --json document"
            )
        path, size, kind = report(source, out, view=view)
        typer.echo(f"{describe(path, size)}: the report of a {kind}")
