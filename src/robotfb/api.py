"""The library entry points take a run the same way: a dict, a :class:`RunConfig`, a TOML path
or None (the paper's scenario); :func:`check_gains` and :func:`compare` also take a built
:class:`~robotfb.sim.build.Setup`.

    from robotfb import check_gains, compare, simulate
    simulate("examples/paper.toml");  check_gains({"gains": {"Kc": 20}});  compare(None, ["kalman"])
"""

from __future__ import annotations

from typing import Any

from robotfb.sim.build import RunLike, as_config, as_setup

__all__ = ["RunLike", "as_config", "as_setup", "check_gains", "compare"]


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
