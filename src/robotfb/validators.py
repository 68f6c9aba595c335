"""Small validators shared by plugin option models."""

from __future__ import annotations

import typing
from typing import Annotated, Any

from pydantic import AfterValidator


def two_axes(v: str) -> str:
    """Two different Cartesian axes among x, y, z, e.g. ``"xz"``.

    Raises
    ------
    ValueError
        Otherwise.
    """
    if len(v) != 2 or len(set(v)) != 2 or not set(v) <= set("xyz"):
        raise ValueError(f"must be two different axes among x, y, z (got {v!r})")
    return v


TwoAxes = Annotated[str, AfterValidator(two_axes)]


def _accepts_bool(annotation: Any) -> bool:
    if annotation is bool:
        return True
    return any(_accepts_bool(a) for a in typing.get_args(annotation))


def bool_option(model: Any, values: dict[str, Any]) -> tuple[str, Any] | None:
    """The first of ``values`` that is a boolean (or holds one) for a field of ``model`` (a
    pydantic model class) that takes no boolean, as ``(field, value)``; else None. pydantic
    reads ``true`` as 1.0 for a float field: a plugin's numeric option given ``true`` would be
    1 without a word."""
    fields = getattr(model, "model_fields", {})
    for name, v in values.items():
        field = fields.get(name)
        if field is None or _accepts_bool(field.annotation):
            continue
        items = v if isinstance(v, list | tuple) else [v]
        if any(isinstance(x, bool) for x in items):
            return name, v
    return None


def _gains(low: float, strict: bool) -> Any:
    def check(v: Any) -> Any:
        if v is None:
            return v
        vals = v if isinstance(v, tuple | list) else (v,)
        bad = [x for x in vals if not (x > low if strict else x >= low)]
        if bad:
            raise ValueError(f"must be {'>' if strict else '>='} {low:g} (got {bad[0]!r})")
        return v

    return check


#: a gain per task coordinate (or one for all), every element > 0 (a stiffness, a rate)
PositiveGains = Annotated[float | tuple[float, ...], AfterValidator(_gains(0.0, True))]
#: a gain per coordinate (or one for all), every element >= 0 (a damping)
NonNegativeGains = Annotated[float | tuple[float, ...], AfterValidator(_gains(0.0, False))]
