"""Where the values of a configuration came from, and how an error names them.

:class:`Origins` is a configuration's file name that also records which values the command line
gave (a flag or a ``--set``); :func:`where` words the place of a value for an error message from
it, and :func:`format_validation_error` turns pydantic's errors into one such line each.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pydantic import ValidationError

from robotfb.errors import cut

__all__ = ["Origins", "format_validation_error", "show", "where"]


def show(v: Any) -> str:
    """Numbers as a person writes them: 39, 0.001, [39, 30]."""
    arr = np.atleast_1d(np.asarray(v, float))
    items = ", ".join(f"{x:g}" for x in arr)
    return items if arr.size == 1 and np.ndim(v) == 0 else f"[{items}]"


def _place(loc: tuple[Any, ...]) -> str:
    return "[" + " -> ".join(cut(str(p), 40) for p in loc) + "]"


def _got(value: Any) -> str:
    return cut(repr(value))


class Origins(str):
    """The name of a configuration's file (``""`` without one) that also records which values
    the command line gave, so that an error names the origin of the value it is about.

    ``given`` maps a place (``("simulation", "dt")``) to the option that set it: a flag
    (``"--dt"``) or a ``--set KEY=VALUE``; every other value comes from the file (named by the
    file and its field) or is a default. It is a ``str`` (the file's name), so every function
    that takes the ``source`` of a configuration takes it unchanged; :func:`where` reads it.
    """

    given: dict[tuple[str, ...], str]

    def __new__(
        cls, source: str | None, given: dict[tuple[str, ...], str] | None = None
    ) -> Origins:
        self = super().__new__(cls, source or "")
        self.given = dict(given or {})
        return self

    def __reduce__(self) -> tuple[Any, ...]:
        return (Origins, (str(self), self.given))

    def origin(self, loc: tuple[str, ...]) -> str | None:
        """The option that gave the value at ``loc`` (or at a section above it), else the
        options that gave values inside ``loc`` (``--set foo.bar=1`` for an unknown section
        ``[foo]``), else None."""
        for i in range(len(loc), 0, -1):
            found = self.given.get(loc[:i])
            if found is not None:
                return found
        inside = [o for k, o in self.given.items() if len(k) > len(loc) and k[: len(loc)] == loc]
        return " and ".join(dict.fromkeys(inside)) if inside and loc else None


def where(source: str | None, place: str | tuple[Any, ...], flag_colon: bool = True) -> str:
    """The words that name ``place`` (``"gains -> Ko1"`` or a tuple) in an error message.

    ``--set gains.Ko1=-3: [gains -> Ko1]`` for a value given with ``--set``; ``--dt`` (with a
    colon unless ``flag_colon`` is False: ``--dt must be > 0``) for a value a flag gave;
    ``cfg.toml: [gains -> Ko1]`` for a file's value, ``[gains -> Ko1]`` without a file.
    """
    loc = tuple(place.split(" -> ")) if isinstance(place, str) else tuple(map(str, place))
    tag = _place(loc) if loc else "[]"
    origin = source.origin(loc) if isinstance(source, Origins) else None
    if origin is None:
        return f"{source}: {tag}" if source else tag
    if origin.startswith("--set "):
        return f"{origin}: {tag}"
    return f"{origin}:" if flag_colon else origin


_BOUNDS = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<",
           "less_than_equal": "<="}  # fmt: skip


def format_validation_error(
    err: ValidationError, source: str | None = None, prefix: tuple[Any, ...] = ()
) -> str:
    """One line per error: the place (see :func:`where`: the file and field, the flag or the
    ``--set`` that gave the value) and the message."""
    lines = []
    for e in err.errors(include_url=False):
        loc = prefix + tuple(p for p in e["loc"] if not str(p).startswith("function-"))
        typ, ctx, inp = e["type"], e.get("ctx") or {}, e.get("input")
        if typ == "value_error":
            msg = str(ctx.get("error", e["msg"]))
        elif typ in _BOUNDS:
            bound = next(iter(ctx.values()))
            shown = show(inp) if isinstance(inp, int | float) else _got(inp)
            msg = f"must be {_BOUNDS[typ]} {show(bound)} (got {shown})"
        elif typ == "extra_forbidden":
            msg = "is not a known setting"
        elif typ == "missing":
            msg = "is required"
        elif typ == "literal_error":
            msg = f"must be {ctx.get('expected')} (got {_got(inp)})"
        elif typ in ("int_type", "int_parsing", "int_from_float"):
            msg = f"must be a whole number (got {_got(inp)})"
        elif typ in ("string_type",):
            msg = f"must be a string (got {_got(inp)})"
        elif typ in ("model_type", "dict_type"):
            msg = f"must be a table (got {_got(inp)})"
        else:
            msg = f"{e['msg']} (got {_got(inp)})"
        lines.append(f"{where(source, loc, flag_colon=False)} {cut(msg, 300)}")
    return "\n".join(lines)
