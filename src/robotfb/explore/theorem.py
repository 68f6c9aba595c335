"""What Theorem 1's check says about a run: its verdict and the region radius R of (53)-(54).

The check (``robotfb check-gains``) is :func:`robotfb.analysis.conditions.check_gains`; its
verdict is one of ``pass``, ``fail``, ``inconclusive`` and ``not applicable``, and R is its
``bounds["R"]`` bracket. A check that cannot decide is reported as such, never as a pass.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

#: the check's verdicts that decide (the others, "inconclusive" and "not applicable", do not)
DECIDED = {"pass": True, "fail": False}


@dataclass(frozen=True)
class Theorem:
    """Verdict (True: the conditions hold, False: they fail, None: undecided) and radius R.

    ``radius`` is the lower end of R's bracket (the radius the theorem can vouch for);
    ``radius_hi`` the upper end (None when unbounded). ``text`` is the check's verdict.
    """

    verdict: bool | None
    radius: float | None
    text: str
    radius_hi: float | None = None

    @property
    def label(self) -> str:
        """``holds`` / ``fails`` / the check's verdict when it does not decide."""
        if self.verdict is True:
            return "holds"
        if self.verdict is False:
            return "fails"
        return self.text or "unknown"


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def theorem(
    setup: Any, *, samples: int = 500, seed: int = 0, effort: float | None = None
) -> Theorem:
    """Run ``check_gains`` on ``setup`` (no sensitivity study) and read its verdict and R.

    ``effort`` is the check's work budget (None: the check's default).
    """
    from robotfb.analysis.conditions import check_gains

    kw: dict[str, Any] = {} if effort is None else {"effort": effort}
    check = check_gains(setup, samples=samples, seed=seed, sensitivity=False, **kw)
    R = check.bounds.get("R")
    lo, hi = (None, None) if R is None else (_finite(R.lo), _finite(R.hi))
    return Theorem(DECIDED.get(check.verdict), lo, check.verdict, hi)
