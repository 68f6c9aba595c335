"""``--set KEY=VALUE`` and ``--q0``: command-line values for any configuration key.

``KEY`` is dotted (``gains.Ko1``, ``robot.frame``, ``observers.high-gain.bandwidth``); ``VALUE`` is
read as a TOML value (``40``, ``[40, 30]``, ``true``, ``"tool0"``) and, when it is not one, as a
string (``--set robot.frame=tool0``). The values are validated with the rest of the
configuration, and an error about a value given with ``--set`` names that ``--set``.
"""

from __future__ import annotations

import re
import tomllib
from typing import Any

from robotfb.errors import ConfigError, RobotfbError

_KEY = re.compile(r"^[A-Za-z_][A-Za-z0-9_-]*(\.[A-Za-z0-9_][A-Za-z0-9_-]*)*$")


def parse_value(text: str) -> Any:
    """A TOML value, else the text itself as a string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def parse_sets(items: list[str] | None) -> list[tuple[str, str, Any]]:
    """``(key, text, value)`` per ``--set KEY=VALUE``.

    Raises
    ------
    RobotfbError
        For an item without ``=`` or with a malformed key.
    """
    out = []
    for item in items or []:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not _KEY.match(key):
            raise RobotfbError(
                f"--set {item}: expected KEY=VALUE with a dotted key, e.g. --set gains.Ko1=40"
            )
        out.append((key, text.strip(), parse_value(text.strip())))
    return out


def as_dict(sets: list[tuple[str, str, Any]]) -> dict[str, Any]:
    """The ``--set`` values as a nested configuration dict (later items win)."""
    out: dict[str, Any] = {}
    for key, _, val in sets:
        parts = key.split(".")
        node = out
        for i, p in enumerate(parts[:-1]):
            nxt = node.get(p)
            if not isinstance(nxt, dict):
                if nxt is not None:
                    raise RobotfbError(
                        f"--set {key}: {'.'.join(parts[: i + 1])} was set to a value, not a table"
                    )
                nxt = node[p] = {}
            node = nxt
        node[parts[-1]] = val
    return out


def parse_q0(text: str | None) -> list[float] | None:
    """``--q0 0.1,0.2`` (commas or spaces; brackets optional) as a list of floats."""
    if text is None:
        return None
    items = [t for t in re.split(r"[,\s]+", text.strip().strip("[]")) if t]
    try:
        vals = [float(t) for t in items]
    except ValueError:
        raise RobotfbError(f"--q0 {text}: expected numbers separated by commas") from None
    if not vals:
        raise RobotfbError("--q0: expected at least one number")
    return vals


def _place(key: str) -> str:
    return "[" + " -> ".join(key.split(".")) + "]"


def attribute(
    exc: RobotfbError,
    sets: list[tuple[str, str, Any]],
    source: str | None,
    flags: dict[tuple[str, ...], str] | None = None,
) -> RobotfbError:
    """``exc`` with every line about a ``--set`` key prefixed by that ``--set``, and every line
    about a place a command-line option set (``flags``: place -> option, e.g. ``("robot",
    "path")`` -> ``--robot`` for ``--robot urdf:PATH``) naming the option instead of the place
    (the file name removed from those lines)."""
    if not sets and not flags:
        return exc
    lines = []
    for line in str(exc).splitlines():
        body = line[len(source) + 2 :] if source and line.startswith(f"{source}: ") else line
        for key, text, _ in sorted(sets, key=lambda s: -len(s[0])):
            if _place(key) in line:
                line = f"--set {key}={text}: {body}"
                break
        else:
            for place, flag in (flags or {}).items():
                tag = _place(".".join(place))
                if body.startswith(f"{tag} "):
                    line = f"{flag}: {body[len(tag) + 1 :]}"
                    break
        lines.append(line)
    cls = type(exc) if isinstance(exc, ConfigError) else RobotfbError
    return cls("\n".join(lines))
