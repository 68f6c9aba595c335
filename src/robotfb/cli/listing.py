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


def trajectory_options(name: str) -> list[dict[str, str]]:
    """The options of trajectory ``name`` (key, default, description) from its ``Options``
    model (imports the plugin; builds nothing); empty for a plugin without one."""
    from pydantic_core import PydanticUndefined

    from robotfb import registry

    model = getattr(registry.trajectories.load(name), "Options", None)
    out = []
    for key, f in getattr(model, "model_fields", {}).items():
        default = "(required)" if f.default is PydanticUndefined else repr(f.default)
        out.append({"key": key, "default": default, "description": f.description or ""})
    return out


@app.command()
def trajectories(
    json_out: ListJsonOpt = False,
    options: Annotated[
        bool, typer.Option("--options", help="Show each trajectory's options (key = default).")
    ] = False,
) -> None:
    """List registered desired trajectories (with --options: their [trajectory] options)."""
    if not options:
        _list("trajectory", json_out)
        return
    from rich.table import Table
    from rich.text import Text

    from robotfb import registry

    items = [i for i in registry.trajectories.info() if i.error is None]
    if json_out:
        from robotfb.report import to_json

        rows = [{"name": i.name, "description": i.description,
                 "options": trajectory_options(i.name)} for i in items]  # fmt: skip
        typer.echo(to_json({"trajectories": rows, "group": registry.trajectories.group}))
        return
    table = Table(title="trajectory options (\\[trajectory] name = ..., then these keys)",
                  header_style="bold")  # fmt: skip
    for col in ("name", "option = default", "description"):
        table.add_column(col, overflow="fold")
    for item in items:
        table.add_row(Text(item.name, style="bold"), "", Text(item.description))
        for o in trajectory_options(item.name):
            table.add_row("", Text(f"{o['key']} = {o['default']}"), Text(o["description"]))
    _console().print(table)


@app.command()
def controllers(json_out: ListJsonOpt = False) -> None:
    """List registered controllers (the control law: paper, baselines, plugins)."""
    _list("controller", json_out)
