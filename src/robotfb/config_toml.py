"""A run configuration written back as TOML (``robotfb config``), exact for floats.

Floats are written with ``repr`` (shortest round-trip form), so reading the file back with
:func:`robotfb.config.load_config` gives the same numbers bit for bit.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

#: section order of the written file (the order of :class:`robotfb.config.RunConfig`)
ORDER = (
    "robot",
    "model",
    "trajectory",
    "observer",
    "gains",
    "initial",
    "simulation",
    "sensing",
    "actuation",
    "plant",
    "stop",
    "observers",
)
_BARE = re.compile(r"^[A-Za-z0-9_-]+$")


def _key(k: str) -> str:
    return k if _BARE.match(k) else '"' + k.replace("\\", "\\\\").replace('"', '\\"') + '"'


def value(v: Any) -> str:
    """One TOML value (str, bool, int, float, list)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
    if isinstance(v, list | tuple):
        return "[" + ", ".join(value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} as TOML: {v!r}")


def _table(name: str, data: dict[str, Any], out: list[str]) -> None:
    plain = {k: v for k, v in data.items() if not isinstance(v, dict) and v is not None}
    subs = {k: v for k, v in data.items() if isinstance(v, dict)}
    if plain or not subs:
        out.append(f"[{name}]")
        # a plugin's name first
        for k in sorted(plain, key=lambda k: k != "name"):
            out.append(f"{_key(k)} = {value(plain[k])}")
        out.append("")
    for k, v in subs.items():
        _table(f"{name}.{_key(k)}", v, out)


def dumps(data: dict[str, Any], header: str = "") -> str:
    """``data`` (sections of plain values) as TOML text; None values are left out."""
    out = [f"# {line}" if line else "#" for line in header.splitlines()]
    if out:
        out.append("")
    keys = [k for k in ORDER if k in data] + [k for k in data if k not in ORDER]
    for k in keys:
        v = data[k]
        if v is None or (isinstance(v, dict) and not v):
            continue
        _table(_key(k), v, out)
    return "\n".join(out).rstrip() + "\n"


def config_data(cfg: Any) -> dict[str, Any]:
    """Every value of a :class:`robotfb.config.RunConfig`, as plain data for :func:`dumps`.

    ``qh0`` and ``y0`` are left out when ``observer_init = "at-rest"`` sets them; URDF paths
    are made absolute (a configuration file resolves relative paths against its own folder)
    and the URDF text a configuration carries (``urdf_file``) is left out.
    """
    from robotfb.config_files import CARRIED

    data = cfg.model_dump(mode="python")
    for key in ("robot", "model"):  # absolute: a written file resolves paths against its folder
        sec = data.get(key)
        if isinstance(sec, dict):
            sec.pop(CARRIED, None)  # the file's text: the path names it
            if isinstance(sec.get("path"), str):
                sec["path"] = str(Path(sec["path"]).expanduser().resolve())
    if data.get("initial", {}).get("observer_init") == "at-rest":
        data["initial"].pop("qh0", None)
        data["initial"].pop("y0", None)
    return _plain(data)


def _plain(v: Any) -> Any:
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items() if x is not None}
    if isinstance(v, tuple | list):
        return [_plain(x) for x in v]
    return v


def _flat(data: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in data.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flat(v, key + "."))
        else:
            out[key] = v
    return out


def differences(cfg: Any, base: Any | None = None) -> list[tuple[str, Any]]:
    """Dotted keys of ``cfg`` whose value differs from ``base`` (default: the paper's scenario,
    ``RunConfig()``), with their values, in file order."""
    from robotfb.config import RunConfig

    mine = _flat(config_data(cfg))
    ref = _flat(config_data(base if base is not None else RunConfig()))
    return [(k, v) for k, v in mine.items() if ref.get(k, _MISSING) != v]


_MISSING = object()
