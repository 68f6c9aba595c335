"""What Theorem 1's check says about a run, read from :func:`check_gains`'s public result only.

The check (``robotfb check-gains``) is owned by :mod:`robotfb.theorem.conditions`; this module
reads its verdict and the region radius R of (53)-(54) generically, so that a check which
cannot decide (a verdict other than hold / fail) is reported as "unknown", never as a pass.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

_PASS = {"holds", "hold", "pass", "passes", "passed", "certified", "true", "yes", "ok"}
_FAIL = {"fails", "fail", "failed", "false", "no", "violated", "refuted"}


@dataclass(frozen=True)
class Theorem:
    """Verdict (True: the conditions hold, False: they fail, None: unknown) and radius R.

    ``radius`` is R, or the lower end of R's bracket when the check brackets it (the radius the
    theorem can vouch for); ``radius_hi`` the upper end (equal to ``radius`` for a number,
    None when unbounded).
    """

    verdict: bool | None
    radius: float | None
    text: str
    radius_hi: float | None = None

    @property
    def label(self) -> str:
        """``holds`` / ``fails`` / the check's own word for an undecided verdict."""
        if self.verdict is True:
            return "holds"
        if self.verdict is False:
            return "fails"
        return self.text or "unknown"


def _verdict(v: Any) -> tuple[bool | None, str]:
    if isinstance(v, bool):
        return v, "holds" if v else "fails"
    if isinstance(v, str):
        w = v.strip().lower()
        return (True if w in _PASS else False if w in _FAIL else None), v
    return None, "unknown"


def _num(v: Any) -> float | None:
    if isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v):
        return float(v)
    return None


def _radius(d: dict[str, Any]) -> tuple[float | None, float | None]:
    """R from a check's plain values: a number, or a ``{"bracket": [lo, hi]}``."""
    for src in (d.get("bounds") or {}, d.get("region") or {}, d):
        for key in ("radius", "R"):
            v = src.get(key) if isinstance(src, dict) else None
            if _num(v) is not None:
                return _num(v), _num(v)
            if isinstance(v, dict) and isinstance(v.get("bracket"), list | tuple):
                lo, hi = [*v["bracket"], None, None][:2]
                if _num(lo) is not None:
                    return _num(lo), _num(hi)
    return None, None


def theorem(
    setup: Any, *, samples: int = 500, seed: int = 0, effort: float | None = None
) -> Theorem:
    """Run ``check_gains(setup, samples=..., seed=...)`` and read its verdict and radius.

    ``effort`` (the check's work budget, where it has one) is passed when given; the check's
    optional sensitivity study is switched off where it exists (not needed here).
    """
    import inspect

    from robotfb.theorem.conditions import check_gains

    params = inspect.signature(check_gains).parameters
    kw: dict[str, Any] = {"samples": samples, "seed": seed}
    if effort is not None and "effort" in params:
        kw["effort"] = effort
    if "sensitivity" in params:
        kw["sensitivity"] = False
    check = check_gains(setup, **kw)
    d: dict[str, Any] = check.as_dict() if hasattr(check, "as_dict") else {}
    raw = d.get("verdict", d.get("holds", getattr(check, "holds", None)))
    verdict, text = _verdict(raw)
    lo, hi = _radius(d)
    return Theorem(verdict, lo, text, hi)
