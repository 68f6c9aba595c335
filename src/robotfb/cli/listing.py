"""``robotfb robots | observers | trajectories``: what the registry holds (builds no model)."""

from __future__ import annotations

from robotfb.cli.common import _console, app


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
