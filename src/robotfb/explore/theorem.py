"""What Theorem 1's check says about a run, read from :func:`check_gains`'s public result only.

The check (``robotfb check-gains``) is owned by :mod:`robotfb.analysis.conditions`; this module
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
    """Verdict (True: the conditions hold, False: they fail, None: unknown) and radius R."""

    verdict: bool | None
    radius: float | None
    text: str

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


def _radius(d: dict[str, Any]) -> float | None:
    for src in (d.get("bounds") or {}, d.get("region") or {}, d):
        for key in ("radius", "R"):
            v = src.get(key) if isinstance(src, dict) else None
            if isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v):
                return float(v)
    return None


def theorem(setup: Any, *, samples: int = 500, seed: int = 0) -> Theorem:
    """Run ``check_gains(setup, samples=..., seed=...)`` and read its verdict and radius."""
    from robotfb.analysis.conditions import check_gains

    check = check_gains(setup, samples=samples, seed=seed)
    d: dict[str, Any] = check.as_dict() if hasattr(check, "as_dict") else {}
    raw = d.get("verdict", d.get("holds", getattr(check, "holds", None)))
    verdict, text = _verdict(raw)
    radius = _radius(d)
    if radius is None:
        b = getattr(check, "bounds", None)
        r = getattr(b, "radius", None)
        radius = float(r) if isinstance(r, int | float) else None
    return Theorem(verdict, radius, text)
