"""Options that depend on each other, and ``--json``'s stdout: what a command knows about its
own command line beyond the values (which flags were given, and where stdout goes).

:func:`only_with` refuses an option that does nothing without another (``check-gains --margin``
without ``--suggest``); :func:`given` says whether the command line gave a parameter (not its
default). :func:`json_mode` sends every other print to stderr while a command prints a JSON
document, which :func:`echo_json` writes to the real stdout.
"""

from __future__ import annotations

import sys
from typing import Any

import typer

from robotfb.errors import RobotfbError


def _context() -> Any:
    """The click context of the command running (None outside one)."""
    try:  # Typer >= 0.2x runs its own copy of click
        from typer._click.globals import get_current_context
    except ImportError:  # pragma: no cover - an older Typer on click itself
        from click import get_current_context
    return get_current_context(silent=True)


def only_with(needs: str, applies: bool, *params: str) -> None:
    """Refuse options given on the command line that do nothing without ``needs`` (an option
    the command did not get): ``check-gains --margin 0.5`` without ``--suggest`` would be
    silently ignored. ``params`` are the parameter names; the message names their flags.

    Raises
    ------
    RobotfbError
        ``"--margin only applies with --suggest"``.
    """
    if applies:
        return
    for name in params:
        flag = given(name)
        if flag is not None:
            raise RobotfbError(f"{flag} only applies with {needs}; give both or neither")


def given(param: str) -> str | None:
    """The flag of the current command's parameter ``param`` when the command line gave it
    (not its default), else None."""
    try:  # Typer >= 0.2x runs its own copy of click
        from typer._click.core import ParameterSource
    except ImportError:  # pragma: no cover - an older Typer on click itself
        from click.core import ParameterSource
    ctx = _context()
    if ctx is None:
        return None
    for p in ctx.command.params:
        if p.name == param and ctx.get_parameter_source(p.name) == ParameterSource.COMMANDLINE:
            return max(p.opts, key=len)
    return None


#: the real stdout while ``--json`` sends every other print (a plugin's, a library's) to stderr
_JSON_STDOUT: list[Any] = []


def json_mode(on: bool) -> None:
    """With ``on``: until the command ends, what is printed to stdout goes to stderr, so that
    stdout holds the JSON document alone (:func:`echo_json`) even when a plugin prints."""
    if not on or _JSON_STDOUT:
        return
    ctx = _context()
    if ctx is None:
        return
    real = sys.stdout
    _JSON_STDOUT.append(real)
    sys.stdout = sys.stderr

    def restore() -> None:
        if sys.stdout is sys.stderr:
            sys.stdout = real
        _JSON_STDOUT.clear()

    ctx.call_on_close(restore)


def json_option(value: bool) -> bool:
    """The callback of ``--json``: :func:`json_mode` when it is given."""
    json_mode(value)
    return value


def echo_json(text: str) -> None:
    """Print the command's JSON document to the real stdout (see :func:`json_mode`)."""
    typer.echo(text, file=_JSON_STDOUT[-1] if _JSON_STDOUT else None)
