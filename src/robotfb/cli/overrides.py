"""The one way command-line values reach a run configuration.

Every scenario flag is sugar for a dotted configuration key (:data:`FLAG_KEYS`: ``--dt`` is
``simulation.dt``, ``--robot urdf:PATH`` is ``robot.name`` and ``robot.path``, ...), and
``--set KEY=VALUE`` names the key itself (``VALUE`` is read as a TOML value, ``40``, ``[40,
30]``, ``true``, ``"tool0"``, and, when it is not one, as a string). :func:`layer` puts them on
the file's values, flags first and ``--set`` last, and records once where each value came
from (an :class:`robotfb.origins.Origins`), so that an error about a value names the flag, the
``--set`` or the file and field that gave it.
"""

from __future__ import annotations

import copy
import re
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from robotfb.errors import ConfigError, RobotfbError, cut
from robotfb.origins import Origins

_KEY = re.compile(r"^[A-Za-z_][A-Za-z0-9_-]*(\.[A-Za-z0-9_][A-Za-z0-9_-]*)*$")

#: the configuration key of each scenario flag (by its parameter name), and the flag
FLAG_KEYS: dict[str, tuple[str, str]] = {
    "robot": ("--robot", "robot.name"),
    "observer": ("--observer", "observer.name"),
    "controller": ("--controller", "controller.name"),
    "trajectory": ("--trajectory", "trajectory.name"),
    "dt": ("--dt", "simulation.dt"),
    "duration": ("--duration", "simulation.duration"),
    "counts": ("--counts", "sensing.counts_per_rev"),
    "noise": ("--noise", "sensing.noise_std"),
    "seed": ("--seed", "sensing.seed"),
    "delay": ("--delay", "sensing.delay"),
    "torque_limit": ("--torque-limit", "actuation.torque_limit"),
    "q0": ("--q0", "initial.q0"),
}
#: the plugin of each plugin section when the configuration names none
DEFAULT_NAMES = {
    "robot": "planar2",
    "observer": "model-free",
    "controller": "paper",
    "trajectory": "paper",
}


@dataclass(frozen=True)
class Given:
    """One value the command line gives: its dotted key, the value and the option that gave
    it (``--dt``, ``--set gains.Ko1=60``)."""

    key: tuple[str, ...]
    value: Any
    origin: str

    @property
    def is_set(self) -> bool:
        """Given with ``--set`` (else a flag)."""
        return self.origin.startswith("--set ")


#: the deepest nesting of arrays and inline tables in a ``--set`` value (no key needs more
#: than 2; deeper values are refused before Python's recursion limit is reached)
MAX_SET_DEPTH = 16
#: the range of a TOML integer: 64-bit signed (TOML 1.0: "If an integer cannot be represented
#: losslessly, an error must be thrown")
INT64 = (-(2**63), 2**63 - 1)


def parse_value(text: str) -> Any:
    """A TOML value, else the text itself as a string.

    Raises
    ------
    ValueError
        For a TOML value beyond the grammar's limits: nested deeper than
        :data:`MAX_SET_DEPTH`, or an integer outside :data:`INT64`.
    """
    depth = nesting(text)
    if depth > MAX_SET_DEPTH:
        raise ValueError(f"arrays or tables nested {depth} deep (at most {MAX_SET_DEPTH})")
    try:
        value = tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text
    except (ValueError, RecursionError):  # an integer of more than 4300 digits
        raise ValueError("an integer outside the 64-bit range of TOML integers") from None
    check_ints(value)
    return value


def nesting(text: str) -> int:
    """The deepest nesting of ``[`` and ``{`` in ``text`` outside quoted strings (an upper
    bound of the TOML value's depth)."""
    depth = deepest = 0
    quote = None
    escaped = False
    for ch in text:
        if quote:
            if escaped:
                escaped = False
            elif ch == "\\" and quote == '"':
                escaped = True
            elif ch == quote:
                quote = None
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif ch in "]}":
            depth -= 1
    return deepest


def check_ints(value: Any) -> None:
    """Refuse an integer outside :data:`INT64` anywhere in ``value`` (lists and tables walked
    without recursion).

    Raises
    ------
    ValueError
        Naming the integer's number of digits.
    """
    stack = [value]
    while stack:
        v = stack.pop()
        if isinstance(v, dict):
            stack.extend(v.values())
        elif isinstance(v, list):
            stack.extend(v)
        elif isinstance(v, int) and not isinstance(v, bool) and not INT64[0] <= v <= INT64[1]:
            try:
                digits = str(len(str(abs(v))))
            except ValueError:  # beyond Python's int-to-text limit
                digits = "more than 4300"
            raise ValueError(
                f"an integer of {digits} digits, outside the 64-bit range of TOML integers"
            )


def parse_set(item: str) -> Given:
    """One ``--set KEY=VALUE``.

    Raises
    ------
    RobotfbError
        For an item without ``=`` or with a malformed key.
    """
    key, sep, text = item.partition("=")
    key = key.strip()
    if not sep or not _KEY.match(key):
        raise RobotfbError(
            f"--set {item}: expected KEY=VALUE with a dotted key, e.g. --set gains.Ko1=40"
        )
    origin = f"--set {key}={text.strip()}"
    try:
        value = parse_value(text.strip())
    except ValueError as exc:
        raise RobotfbError(f"{cut(origin)}: {exc}") from None
    return Given(tuple(key.split(".")), value, origin)


def parse_q0(text: str | None) -> list[float] | None:
    """``--q0 0.1,0.2`` (commas or spaces; brackets optional) as a list of floats."""
    if text is None:
        return None
    body = text.strip().strip("[]").strip()
    items = [t.strip() for t in body.split(",")] if "," in body else body.split()
    if "" in items:  # "0.1,,0.3" or "0.1,": a value left out, not silently dropped
        raise RobotfbError(f"--q0 {text}: an empty value between commas")
    try:
        if not body.isascii():  # float() reads other scripts' digits; TOML does not
            raise ValueError(body)
        vals = [float(t.replace("_", "?")) for t in items]
    except ValueError:
        raise RobotfbError(f"--q0 {text}: expected numbers separated by commas") from None
    if not vals:
        raise RobotfbError("--q0: expected at least one number")
    return vals


def _robot_path(name: str, plugin: str, path: str) -> None:
    """``--robot PLUGIN:PATH`` needs a path and a robot that takes one (URDF robots)."""
    from robotfb import registry
    from robotfb.errors import UnknownNameError

    if not path.strip():
        raise RobotfbError(f"--robot {cut(plugin)}: needs a file path after the colon "
                           f"(--robot {cut(plugin)}:PATH)")  # fmt: skip
    try:
        cls = registry.robots.load(plugin)
    except UnknownNameError as exc:
        raise UnknownNameError(f"--robot: {exc}") from None
    if "path" not in getattr(getattr(cls, "Options", None), "model_fields", {}):
        raise RobotfbError(
            f"--robot {cut(name)}: robot {plugin!r} takes no file (PLUGIN:PATH is for robots "
            "with a path option, e.g. urdf:arm.urdf)"
        )


def given(values: dict[str, Any], sets: Sequence[str] | None = None) -> list[Given]:
    """The command line's values in the order they apply: the flags (``values``: parameter
    name -> value, None when not given; see :data:`FLAG_KEYS`), then every ``--set``."""
    out: list[Given] = []
    for param, (flag, dotted) in FLAG_KEYS.items():
        value = values.get(param)
        if value is None:
            continue
        key = tuple(dotted.split("."))
        if param == "q0":
            value = parse_q0(value)
        if param == "robot" and ":" in value:  # --robot urdf:PATH
            plugin, _, path = value.partition(":")
            _robot_path(value, plugin, path)
            out += [Given(key, plugin, flag), Given(("robot", "path"), path, flag)]
            continue
        out.append(Given(key, value, flag))
    return out + [parse_set(item) for item in sets or []]


def layer(
    data: dict[str, Any], source: str | None, items: Sequence[Given]
) -> tuple[dict[str, Any], Origins]:
    """The file's ``data`` with the command line's ``items`` on top, and where each value came
    from.

    A flag naming another plugin than the section's (``--robot ur5`` on a file's URDF robot)
    replaces that section whole (the old plugin's options would not apply); the same plugin
    keeps the file's other keys (``--robot urdf:OTHER.urdf`` keeps q0, frame, ...). ``--set``
    sets only its key. A later item wins, and is the origin of its key.

    Raises
    ------
    ConfigError, RobotfbError
        A value aimed into a section the file gives as a value (``simulation = 5`` with
        ``--dt``), or into a key a ``--set`` gave a value (``--set gains=1 --set gains.Kc=2``).
    """
    out = copy.deepcopy(data)
    origins: dict[tuple[str, ...], str] = {}
    for item in items:
        node, head = out, item.key[0]
        if len(item.key) > 1 and head in out and not isinstance(out[head], dict):
            if (head,) not in origins:  # the file's value
                flags = dict.fromkeys(g.origin for g in items if g.key[0] == head)
                raise ConfigError(
                    f"{source or 'the configuration'}: [{head}] must be a table (got "
                    f"{cut(repr(out[head]))}); {' and '.join(flags)} cannot be combined with it"
                )
        if item.key[1:] == ("name",) and head in DEFAULT_NAMES and not item.is_set:
            section = out.get(head)
            name = section.get("name", DEFAULT_NAMES[head]) if isinstance(section, dict) else None
            if name != item.value:  # another plugin: its section starts afresh
                out[head] = {}
                origins = {k: v for k, v in origins.items() if k[0] != head}
        for i, part in enumerate(item.key[:-1]):
            nxt = node.get(part)
            if not isinstance(nxt, dict):
                if nxt is not None:
                    raise RobotfbError(
                        f"{item.origin}: {'.'.join(item.key[: i + 1])} was set to a value, "
                        "not a table"
                    )
                nxt = node[part] = {}
            node = nxt
        node[item.key[-1]] = copy.deepcopy(item.value)
        origins = {k: v for k, v in origins.items() if k[: len(item.key)] != item.key}
        origins[item.key] = item.origin
    return out, Origins(source, origins)
