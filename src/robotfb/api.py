"""The library entry points take a run the same way: a dict, a :class:`RunConfig`, a TOML path
or None (the paper's scenario); :func:`check_gains` and :func:`compare` also take a built
:class:`~robotfb.sim.build.Setup`.

    from robotfb import check_gains, compare, simulate
    simulate("examples/paper.toml");  check_gains({"gains": {"Kc": 20}});  compare(None, ["kalman"])
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

RunLike = Any  # dict | RunConfig | str | Path | None


def as_config(config: RunLike = None, source: str | None = None) -> tuple[Any, str | None]:
    """The :class:`RunConfig` of a dict, RunConfig, TOML path or None, and its source name.

    Raises
    ------
    robotfb.errors.ConfigError
        For an invalid configuration or unreadable file.
    TypeError
        For another type.
    """
    from robotfb.config import RunConfig, load_config, parse_config

    if config is None:
        return RunConfig(), source
    if isinstance(config, RunConfig):
        return config, source
    if isinstance(config, dict):
        return parse_config(config, source), source
    if isinstance(config, str | Path):
        return load_config(config), str(config)
    raise TypeError(
        f"a run is a dict, a RunConfig, a TOML path or None (got {type(config).__name__})"
    )


def as_setup(config: RunLike = None, source: str | None = None) -> Any:
    """A built :class:`~robotfb.sim.build.Setup` of anything :func:`as_config` takes (or a
    Setup, returned as it is)."""
    from robotfb.sim.build import Setup, build

    if isinstance(config, Setup):
        return config
    cfg, src = as_config(config, source)
    return build(cfg, src)


def check_gains(config: RunLike = None, **kwargs: Any) -> Any:
    """Theorem 1's sufficient conditions for a run
    (:func:`robotfb.theorem.conditions.check_gains`; keyword arguments are passed on)."""
    from robotfb.theorem.conditions import check_gains as _check

    return _check(as_setup(config), **kwargs)


def compare(config: RunLike = None, observers: list[str] | None = None, **kwargs: Any) -> Any:
    """The baseline and each observer of ``observers`` on one run
    (:func:`robotfb.analysis.compare.compare`; keyword arguments are passed on)."""
    from robotfb.analysis.compare import compare as _compare

    cfg, src = as_config(config, kwargs.pop("source", None))
    return _compare(cfg, list(observers or []), source=src, **kwargs)
