"""Small validators shared by plugin option models."""

from __future__ import annotations

from typing import Annotated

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
