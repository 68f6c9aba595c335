"""Reading a configuration file: regular files only, UTF-8 (a byte-order mark accepted),
relative paths resolved against the file's directory."""

from __future__ import annotations

import stat
import tomllib
from pathlib import Path
from typing import Any

from robotfb.errors import ConfigError, cut

#: a configuration file larger than this is refused unread, bytes
MAX_CONFIG_BYTES = 16 * 2**20


def read_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML file; errors name the file (and line and column for malformed TOML).

    Only a regular file is read (a FIFO or device would block or never end); a UTF-8 byte-order
    mark is accepted; files over :data:`MAX_CONFIG_BYTES` are refused. Relative ``path`` values
    of ``[robot]`` and ``[model]`` are resolved against the file's directory.
    """
    p = Path(path)
    try:
        st = p.stat()
    except FileNotFoundError:
        raise ConfigError(f"{p}: no such configuration file") from None
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read: {exc.strerror or exc}") from None
    if not stat.S_ISREG(st.st_mode):
        kind = "a directory" if stat.S_ISDIR(st.st_mode) else "not a regular file"
        raise ConfigError(f"{p}: is {kind}; a configuration must be a TOML file")
    if st.st_size > MAX_CONFIG_BYTES:
        raise ConfigError(
            f"{p}: {st.st_size} bytes, larger than {MAX_CONFIG_BYTES} (not a configuration)"
        )
    try:
        text = p.read_bytes().decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ConfigError(
            f"{p}: cannot read: not UTF-8 text ({exc.reason} at byte {exc.start})"
        ) from None
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read: {exc.strerror or exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: malformed TOML: {cut(str(exc), 200)}") from None
    except (ValueError, RecursionError):  # an integer over 4300 digits; nesting too deep
        raise ConfigError(
            f"{p}: beyond TOML's limits: an integer outside 64 bits or values nested too deep"
        ) from None
    return resolve_paths(data, p.parent)


def resolve_paths(data: dict[str, Any], base: Path) -> dict[str, Any]:
    """``data`` with a relative ``path`` of ``[robot]`` and ``[model]`` made relative to
    ``base`` (the configuration file's directory), so a configuration works from any directory.
    """
    out = dict(data)
    for key in ("robot", "model"):
        sec = out.get(key)
        if isinstance(sec, dict) and isinstance(sec.get("path"), str):
            target = Path(sec["path"]).expanduser()
            if not target.is_absolute():
                out[key] = {**sec, "path": str(base / target)}
    return out
