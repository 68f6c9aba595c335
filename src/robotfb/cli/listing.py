"""``robotfb robots | observers | trajectories | controllers``: what the registry holds (builds
no model)."""

from __future__ import annotations

from typing import Annotated

import typer

from robotfb.cli.common import _console, app

PLURAL = {
    "robot": "robots",
    "observer": "observers",
    "trajectory": "trajectories",
    "controller": "controllers",
}
ListJsonOpt = Annotated[
    bool, typer.Option("--json", help="Print the list as JSON (name, package, description).")
]


def _list(kind: str, json_out: bool = False) -> None:
    from rich.table import Table

    from robotfb import registry

    reg = getattr(registry, PLURAL[kind])  # registry.robots, .observers, .trajectories
    if json_out:
        from robotfb.report import to_json

        keys = ("name", "package", "description", "error")
        items = [{k: getattr(i, k) for k in keys} for i in reg.info()]
        typer.echo(to_json({PLURAL[kind]: items, "group": reg.group}))
        return
    from rich.text import Text

    table = Table(title=f"registered {PLURAL[kind]} ({reg.group})", header_style="bold")
    for col in ("name", "package", "description"):
        table.add_column(col, overflow="fold")
    for item in reg.info():
        if item.error is None:
            desc = Text(item.description)
        else:
            desc = Text.assemble(("BROKEN: ", "red"), item.error)
        table.add_row(Text(item.name), Text(item.package), desc)
    _console().print(table)


@app.command()
def robots(json_out: ListJsonOpt = False) -> None:
    """List registered robots (name, source package, description); builds no model."""
    _list("robot", json_out)


@app.command()
def observers(json_out: ListJsonOpt = False) -> None:
    """List registered velocity observers."""
    _list("observer", json_out)


@app.command()
def trajectories(json_out: ListJsonOpt = False) -> None:
    """List registered desired trajectories."""
    _list("trajectory", json_out)


@app.command()
def controllers(json_out: ListJsonOpt = False) -> None:
    """List registered controllers (the control law: paper, baselines, plugins)."""
    _list("controller", json_out)
