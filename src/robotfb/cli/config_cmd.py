"""``robotfb config``: the resolved run configuration as TOML.

Every value is written, the robot's chosen defaults (q0, frame, locked joints, Kc, substeps)
included, so ``robotfb simulate --config`` of the output reproduces the run bit for bit.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from robotfb.cli.common import (
    Scenario,
    _user_errors,
    scenario_command,
)


def resolved_toml(setup: object, header: str = "") -> str:
    """The configuration of a built setup as TOML, the plugins' own option values included."""
    from pydantic import BaseModel

    from robotfb.config_toml import config_data, dumps

    data = config_data(setup.config)  # type: ignore[attr-defined]
    for key, block in (
        ("robot", setup.blocks.plant),  # type: ignore[attr-defined]
        ("observer", setup.blocks.observer),  # type: ignore[attr-defined]
        ("trajectory", setup.blocks.trajectory),  # type: ignore[attr-defined]
    ):
        opts = block.options
        if isinstance(opts, BaseModel):
            given = data.get(key, {})
            full = config_data_of(opts)
            data[key] = {"name": given.get("name"), **full, **given}
    return dumps(data, header)


def config_data_of(opts: object) -> dict:
    """A plugin's options model as plain TOML-able data (None values left out)."""
    from robotfb.config_files import CARRIED
    from robotfb.config_toml import _plain

    data = opts.model_dump(mode="python")  # type: ignore[attr-defined]
    data.pop(CARRIED, None)  # the URDF's text: the path names it
    return _plain(data)


@scenario_command("config")
def config_cmd(
    scenario: Scenario,
    out: Annotated[
        Path | None, typer.Option("--out", help="Write the TOML to FILE instead of stdout.")
    ] = None,
) -> None:
    """Print the resolved configuration (same options as simulate) as TOML.

    Robot defaults included: `robotfb simulate --config` of it reproduces the run exactly.
    """
    with _user_errors():
        from robotfb.sim.build import build

        cfg, source = scenario.load()
        setup = build(cfg, source)
        notes = "\n".join(f"{k}: {v}" for k, v in setup.defaults.items())
        header = "robotfb run configuration (robotfb config)" + (
            f"\nrobot defaults:\n{notes}" if notes else ""
        )
        text = resolved_toml(setup, header)
        if out is None:
            typer.echo(text, nl=False)
        else:
            _write(out, text)
            typer.echo(f"wrote {out}")


def _write(out: Path, text: str) -> None:
    """``config --out FILE``: write the TOML (a directory, or a file that cannot be written:
    one line naming --out)."""
    from robotfb.errors import RobotfbError

    if out.is_dir():
        raise RobotfbError(f"--out {out}: is a directory; name a file in it")
    if out.is_fifo() or out.is_socket():  # the write would block until something reads it
        raise RobotfbError(f"--out {out}: is a FIFO or a socket, not a file to write")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise RobotfbError(f"--out {out}: could not be written ({exc.strerror or exc})") from None
