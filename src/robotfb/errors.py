"""Exceptions that the CLI turns into one-line messages (exit code 2), and the limits shared by
the library and the command line whose refusals they state."""

from __future__ import annotations

#: the largest resolution of a figure, dots per inch: a 13 x 12 inch figure at 600 dpi is 56
#: megapixels (about 225 MB while drawn); 100000 dpi asked for terabytes (issue 25)
DPI_MAX = 600


class RobotfbError(Exception):
    """A known, user-facing error: bad input, unknown plugin name, invalid configuration."""


class ConfigError(RobotfbError):
    """An invalid run configuration; the message names the offending field or file."""


class UnknownNameError(RobotfbError):
    """A plugin name that is not registered; the message suggests close matches."""


def cut(text: str, limit: int = 80) -> str:
    """``text`` cut to ``limit`` characters, saying how many more there were (a huge bad value
    is not echoed whole into a message)."""
    if len(text) <= limit:
        return text
    return f"{text[:limit]}... ({len(text) - limit} more characters)"
