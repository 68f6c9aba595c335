"""The library entry points take a run the same way: a dict, a :class:`RunConfig`, a TOML path
or None (the paper's scenario); :func:`check_gains` and :func:`compare` also take a built
:class:`~robotfb.sim.build.Setup`.

    from robotfb import check_gains, compare, simulate
    simulate("examples/paper.toml");  check_gains({"gains": {"Kc": 20}});  compare(None, ["kalman"])
"""

from __future__ import annotations

import math
import numbers
from typing import Any

from robotfb.sim.build import RunLike, as_config, as_setup

__all__ = ["MAX_CHECK_SAMPLES", "RunLike", "as_config", "as_setup", "check_gains", "compare"]

#: the most random states a gain check samples (about a minute of work on planar2)
MAX_CHECK_SAMPLES = 10_000_000
#: the range of a check's ``effort`` (the scale of its branch-and-bound box budgets), as the
#: command line's ``check-gains --effort``
EFFORT_RANGE = (0.01, 100.0)


def whole(value: Any, name: str, lo: int, hi: int) -> int:
    """``value`` as an int in ``lo..hi``.

    Raises
    ------
    TypeError
        For a value that is not an int (a bool, a float, a string).
    ValueError
        For an int outside the range.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be a whole number (got {type(value).__name__} {value!r})")
    value = int(value)  # a numpy integer as a Python int
    if not lo <= value <= hi:
        raise ValueError(f"{name} must be in {lo}..{hi} (got {value})")
    return value


def positive_number(value: Any, name: str, zero: bool = False, inf: bool = False) -> float:
    """``value`` when it is a finite real number > 0 (>= 0 when ``zero``; ``inf`` allowed
    when ``inf``).

    Raises
    ------
    TypeError
        For a value that is not a number (a bool, a string).
    ValueError
        For NaN, an infinity, or a number out of range.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):  # numpy scalars pass
        raise TypeError(f"{name} must be a number (got {type(value).__name__} {value!r:.80})")
    value = float(value)
    if not ((math.isfinite(value) or (inf and value > 0)) and (value >= 0 if zero else value > 0)):
        what = "a number" if inf else "a finite number"
        raise ValueError(f"{name} must be {what} {'>=' if zero else '>'} 0 (got {value})")
    return float(value)


#: the most noisy runs per row of a comparison, as ``compare --seeds``
MAX_SEEDS = 100_000


def check_gains(config: RunLike = None, **kwargs: Any) -> Any:
    """Theorem 1's sufficient conditions for a run
    (:func:`robotfb.theorem.conditions.check_gains`; keyword arguments are passed on).

    Raises
    ------
    TypeError, ValueError
        For ``samples`` (1..:data:`MAX_CHECK_SAMPLES`), ``seed`` (0..2**63 - 1) or ``effort``
        (:data:`EFFORT_RANGE`) of another type or out of range, and for ``kn``,
        ``sigma_floor``, ``tol`` (finite, > 0), ``radius`` (> 0, inf: unbounded) or ``margin``
        (finite, >= 0) that are not.
    """
    from robotfb.theorem.conditions import check_gains as _check

    if "samples" in kwargs:
        kwargs["samples"] = whole(kwargs["samples"], "samples", 1, MAX_CHECK_SAMPLES)
    if "seed" in kwargs:
        kwargs["seed"] = whole(kwargs["seed"], "seed", 0, 2**63 - 1)
    for name in ("radius", "kn", "sigma_floor", "tol", "margin"):  # NaN or -1 ran forever
        if kwargs.get(name) is not None:
            positive_number(kwargs[name], name, zero=name == "margin", inf=name == "radius")
    if "effort" in kwargs:
        e = kwargs["effort"]
        if isinstance(e, bool) or not isinstance(e, numbers.Real):
            raise TypeError(f"effort must be a number (got {type(e).__name__} {e!r})")
        if not EFFORT_RANGE[0] <= e <= EFFORT_RANGE[1]:  # NaN fails too
            lo, hi = EFFORT_RANGE
            raise ValueError(f"effort must be in {lo:g}..{hi:g} (got {e})")
    return _check(as_setup(config), **kwargs)


def compare(config: RunLike = None, observers: str | list[str] | None = None, **kwargs: Any) -> Any:
    """The baseline and each observer of ``observers`` on one run
    (:func:`robotfb.analysis.compare.compare`; keyword arguments are passed on).

    ``observers`` is a list of observer names, or one name (``"kalman"``); so is the keyword
    ``controllers``. Whole numbers may be numpy integers.

    Raises
    ------
    TypeError
        For ``observers`` or ``controllers`` that is not a name or a list or tuple of names,
        or ``seeds`` that is not a whole number.
    ValueError
        For ``seeds`` outside 1..:data:`MAX_SEEDS`.
    """
    from robotfb.analysis.compare import compare as _compare

    if isinstance(observers, str):
        observers = [observers]
    if observers is not None and not (
        isinstance(observers, list | tuple) and all(isinstance(o, str) for o in observers)
    ):
        raise TypeError(f"observers must be a list of observer names (got {observers!r:.80})")
    if "seeds" in kwargs:  # 0 or -1 gave an empty comparison, 1e9 ran until killed
        kwargs["seeds"] = whole(kwargs["seeds"], "seeds", 1, MAX_SEEDS)
    ctls = kwargs.get("controllers")
    if isinstance(ctls, str):  # one name, not its letters
        kwargs["controllers"] = ctls = [ctls]
    if ctls is not None and not (
        isinstance(ctls, list | tuple) and all(isinstance(c, str) for c in ctls)
    ):
        raise TypeError(f"controllers must be a list of controller names (got {ctls!r:.80})")
    cfg, src = as_config(config, kwargs.pop("source", None))
    return _compare(cfg, list(observers or []), source=src, **kwargs)
