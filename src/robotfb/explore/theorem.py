"""What Theorem 1's check says about a run, for the columns of ``roa`` and ``tune``.

The check (``robotfb check-gains``) is owned by :mod:`robotfb.theorem.conditions`; this module
maps its four-valued verdict to True (PASS) / False (FAIL) / None (INCONCLUSIVE or NOT
APPLICABLE: the program cannot say, never reported as a pass) and reads the region radius R of
(53)-(54) from its ``R`` bracket.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from robotfb.errors import RobotfbError
from robotfb.theorem.verdict import GainCheck, finite

EFFORT = (0.01, 100.0)
"""Range of a check's work budget (``check-gains --effort``'s: 1 is about 10 s, 100 about
1000 s of branch and bound on a quiet machine)."""
MAX_SAMPLES = 1_000_000
"""Most random states of a sampled check (``--check-samples``, ``--theorem-samples``)."""


def check_effort(value: float | None, flag: str) -> float | None:
    """``value`` when it is None or in :data:`EFFORT`.

    Raises
    ------
    RobotfbError
        Naming ``flag`` otherwise.
    """
    if value is None:
        return None
    lo, hi = EFFORT
    if not (isinstance(value, int | float) and lo <= value <= hi):
        raise RobotfbError(f"{flag} must be in {lo:g}..{hi:g} (got {value!r}); 1 is about 10 s")
    return float(value)


def check_samples(value: int, flag: str, *, zero: bool = False) -> int:
    """``value`` when it is a whole number in 1..:data:`MAX_SAMPLES` (0 too when ``zero``).

    Raises
    ------
    RobotfbError
        Naming ``flag`` otherwise.
    """
    lo = 0 if zero else 1
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= MAX_SAMPLES:
        what = " (0: skip the check)" if zero else ""
        raise RobotfbError(f"{flag} must be a whole number in {lo}..{MAX_SAMPLES}{what} "
                           f"(got {value!r})")  # fmt: skip
    return value


#: :attr:`GainCheck.verdict` -> :attr:`Theorem.verdict`
VERDICTS: dict[str, bool | None] = {
    "pass": True,
    "fail": False,
    "inconclusive": None,
    "not applicable": None,
}


@dataclass(frozen=True)
class Theorem:
    """Verdict (True: the conditions hold, False: they fail, None: unknown) and radius R.

    ``radius`` is the lower end of R's bracket (the radius the theorem can vouch for),
    ``radius_hi`` the upper end (None when unbounded); both None when the check has no R.
    """

    verdict: bool | None
    radius: float | None
    text: str
    radius_hi: float | None = None

    @property
    def label(self) -> str:
        """``holds`` / ``fails`` / the check's verdict when it cannot decide."""
        if self.verdict is True:
            return "holds"
        if self.verdict is False:
            return "fails"
        return self.text


def of_check(check: GainCheck) -> Theorem:
    """The :class:`Theorem` of a finished check."""
    if check.verdict not in VERDICTS:  # a programming error, not a user's
        raise ValueError(f"unknown check-gains verdict {check.verdict!r}")
    r = check.bounds.get("R")
    lo, hi = (None, None) if r is None else (finite(r.lo), finite(r.hi))
    return Theorem(VERDICTS[check.verdict], lo, check.verdict, hi)


def theorem(
    setup: Any, *, samples: int = 500, seed: int = 0, effort: float | None = None
) -> Theorem:
    """Run :func:`~robotfb.theorem.conditions.check_gains` (no sensitivity study; ``effort``
    when given) and read its verdict and radius."""
    from robotfb.theorem.conditions import check_gains

    kw: dict[str, Any] = {"samples": samples, "seed": seed, "sensitivity": False}
    if effort is not None:
        kw["effort"] = effort
    return of_check(check_gains(setup, **kw))
