"""The verdict of Theorem 1's check: brackets of the bounds, one row per condition, and the
decision PASS / FAIL / INCONCLUSIVE / NOT APPLICABLE from them (:func:`decide`).

The rules are those of :mod:`robotfb.theorem.conditions` (its docstring): PASS only when every
condition holds with the upper ends of the brackets, FAIL when one fails already with the lower
ends, INCONCLUSIVE otherwise.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from fractions import Fraction
from typing import Any

import numpy as np

__all__ = ["SAFETY", "Bracket", "Condition", "GainCheck", "Progress", "decide", "kn_interval"]

#: relative safety on every comparison of a bound with a gain (float rounding of the rhs)
SAFETY = 1e-12
Progress = Callable[[str, int, int], None]


@dataclass
class Bracket:
    """``lo <= value <= hi`` and how the ends were obtained."""

    lo: float
    hi: float
    how: str

    def as_dict(self) -> dict[str, Any]:
        """``{"bracket": [lo, hi], "how": ...}`` (inf as None in JSON)."""
        return {"bracket": [_j(self.lo), _j(self.hi)], "how": self.how}


def _j(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


@dataclass
class Condition:
    """One row: ``lhs >= rhs``, ``rhs`` in ``[rhs_lo, rhs_hi]``; status holds/fails/undecided."""

    name: str
    equation: str
    lhs: float
    rhs_lo: float
    rhs_hi: float
    status: str

    @property
    def holds(self) -> bool:
        """True when the row certainly holds."""
        return self.status == "holds"


@dataclass
class GainCheck:
    """The whole check: brackets, rows, the feasible kn, the verdict and why."""

    verdict: str  # "pass", "fail", "inconclusive", "not applicable"
    reasons: list[str]
    method: str
    gains: dict[str, Any]
    bounds: dict[str, Bracket] = field(default_factory=dict)
    conditions: list[Condition] = field(default_factory=list)
    kn: float = math.nan
    kn_source: str = ""
    kn_interval: tuple[float, float] | None = None
    region: dict[str, Any] = field(default_factory=dict)
    witnesses: dict[str, Any] = field(default_factory=dict)
    sensitivity: list[dict[str, Any]] = field(default_factory=list)
    seconds: float = 0.0

    @property
    def holds(self) -> bool:
        """True for a PASS."""
        return self.verdict == "pass"

    @property
    def gap(self) -> list[str]:
        """What keeps an INCONCLUSIVE verdict open: each undecided row, lhs vs its bracket."""
        if self.verdict != "inconclusive":
            return []
        out = [
            f"{c.name}: {c.lhs:.6g} vs [{c.rhs_lo:.6g}, {c.rhs_hi:.6g}]"
            for c in self.conditions
            if c.status == "undecided"
        ]
        if self.kn_interval is None and not out and self.conditions:
            out.append("kn: the lower bounds allow some kn, the upper bounds none")
        return out

    @property
    def exit_code(self) -> int:
        """0 pass, 1 fail, 3 inconclusive or not applicable."""
        return {"pass": 0, "fail": 1}.get(self.verdict, 3)

    def as_dict(self) -> dict[str, Any]:
        """Plain values for JSON."""
        return {
            "verdict": self.verdict,
            "reasons": self.reasons,
            "gap": self.gap,
            "method": self.method,
            "gains": self.gains,
            "bounds": {k: b.as_dict() for k, b in self.bounds.items()},
            "kn": _j(self.kn),
            "kn_source": self.kn_source,
            "kn_interval": list(self.kn_interval) if self.kn_interval else None,
            "conditions": [
                {**asdict(c), "rhs": [_j(c.rhs_lo), _j(c.rhs_hi)]} for c in self.conditions
            ],
            "region": self.region,
            "witnesses": self.witnesses,
            "sensitivity": self.sensitivity,
            "seconds": round(self.seconds, 3),
        }


def kn_interval(
    alpha: float, ko2_min: float, kc_min: float, rho_o: float, rho_c: float
) -> tuple[float, float] | None:
    """The kn with alpha > 1/(2 kn), (51) and (52): ``(lo, hi]``, or None when empty."""
    lo = 1.0 / (2.0 * alpha)
    if ko2_min < alpha**2 or kc_min < alpha or not (rho_o < math.inf and rho_c < math.inf):
        return None
    hi51 = (ko2_min / alpha - alpha) / rho_o**2 if rho_o > 0 else math.inf
    hi52 = (kc_min - alpha) / rho_c**2 if rho_c > 0 else math.inf
    hi = min(hi51, hi52) * (1 - SAFETY)
    return (lo, hi) if hi > lo * (1 + SAFETY) else None


def _status(lhs: float, lo: float, hi: float, strict: bool = False) -> str:
    if (lhs > hi * (1 + SAFETY) + 1e-300) if strict else (lhs >= hi * (1 + SAFETY)):
        return "holds"
    if (lhs <= lo * (1 - SAFETY)) if strict else (lhs < lo * (1 - SAFETY)):
        return "fails"
    return "undecided"


def _above_half_over(a: float, kn: float) -> str:
    """``a > 1/(2 kn)`` decided exactly for floats (rationals; equality is false)."""
    if math.isnan(a) or math.isnan(kn):
        return "undecided"
    if kn == 0:
        return "fails"  # 1/(2 kn) = inf
    if math.isinf(a) or math.isinf(kn):
        return "holds" if a > (0.0 if math.isinf(kn) else -math.inf) else "fails"
    two_a_kn = 2 * Fraction(a) * Fraction(kn)
    return "holds" if (two_a_kn > 1 if kn > 0 else two_a_kn < 1) else "fails"


def decide(
    gains: Any,
    zeta1: tuple[list[float], list[float]],
    zeta2: tuple[list[float], list[float]],
    rho_o: tuple[float, float],
    rho_c: tuple[float, float],
    kn: float | None = None,
) -> tuple[list[Condition], float, str, tuple[float, float] | None, str]:
    """Rows of every condition from the brackets, the kn shown, and the verdict they give.

    Returns ``(rows, kn, kn_source, kn_interval_certified, verdict)``; the verdict here is
    ``pass``/``fail``/``inconclusive`` from the conditions alone.
    """
    a = float(gains.alpha)
    ko2, kc = float(np.min(gains.Ko2)), float(np.min(gains.Kc))
    rows = []
    for i in range(len(zeta1[0])):
        lo = zeta1[0][i] + zeta2[0][i] / a
        hi = zeta1[1][i] + zeta2[1][i] / a
        k3 = float(np.atleast_1d(gains.Ko3)[i])
        rows.append(
            Condition(
                f"(48) joint {i + 1}",
                "Ko3_i >= zeta_N1_i + zeta_N2_i / alpha",
                k3,
                lo,
                hi,
                _status(k3, lo, hi),
            )
        )
    cert = kn_interval(a, ko2, kc, rho_o[1], rho_c[1])
    low = kn_interval(a, ko2, kc, rho_o[0], rho_c[0])
    if kn is not None:
        kn_used, src = float(kn), "--kn"
    elif cert is not None:
        kn_used, src = math.sqrt(cert[0] * cert[1]), "middle (geometric) of the certified interval"
    elif low is not None:
        kn_used, src = math.sqrt(low[0] * low[1]), "middle of the interval the lower bounds allow"
    else:
        kn_used, src = 1.01 / (2 * a), "no kn works even with the lower bounds: 1.01/(2 alpha)"
    r51 = (a * (a + kn_used * rho_o[0] ** 2), a * (a + kn_used * rho_o[1] ** 2))
    r52 = (a + kn_used * rho_c[0] ** 2, a + kn_used * rho_c[1] ** 2)
    half = 1 / (2 * kn_used)
    rows += [
        Condition("(51)", "lambda_min(Ko2) >= alpha (alpha + kn rho_o^2)", ko2, *r51, "?"),
        Condition("(52)", "lambda_min(Kc) >= alpha + kn rho_c^2", kc, *r52, "?"),
        Condition("alpha > 1/(2 kn)", "alpha > 1 / (2 kn)", a, half, half, "?"),
    ]
    rows[-3].status = _status(ko2, *r51)
    rows[-2].status = _status(kc, *r52)
    # alpha > 1/(2 kn) decided exactly: both are floats, 2 alpha kn > 1 in rationals (equality
    # is false), no rounding margin needed
    rows[-1].status = _above_half_over(a, kn_used)
    dev = float(np.abs(gains.Ko2 - a * (gains.Ko1 - a)).max())
    ok = dev <= 1e-9 * max(1.0, float(np.abs(gains.Ko2).max()))
    rows.append(
        Condition(
            "Ko2 = alpha (Ko1 - alpha I)",
            "|Ko2 - alpha (Ko1 - alpha I)| = 0",
            0.0 - dev,
            0.0,
            0.0,
            "holds" if ok else "fails",
        )
    )
    pd = float(min(a, *(float(np.min(getattr(gains, k))) for k in ("Ko1", "Ko2", "Ko3", "Kc"))))
    rows.append(
        Condition(
            "positive definite",
            "min over alpha, Ko1, Ko2, Ko3, Kc > 0",
            pd,
            0.0,
            0.0,
            "holds" if pd > 0 else "fails",
        )
    )
    fixed = rows[: len(zeta1[0])] + rows[-2:]
    kn_rows = rows[len(zeta1[0]) : len(zeta1[0]) + 3]
    if kn is not None:
        kn_pass = all(r.holds for r in kn_rows)
        kn_fail = any(r.status == "fails" for r in kn_rows)
    else:
        kn_pass, kn_fail = cert is not None, low is None
    if kn_fail or any(r.status == "fails" for r in fixed):
        verdict = "fail"
    elif kn_pass and all(r.holds for r in fixed):
        verdict = "pass"
    else:
        verdict = "inconclusive"
    return rows, kn_used, src, cert, verdict


def fixed_kn_reason(
    kn: float | None,
    rows: list[Condition],
    cert: tuple[float, float] | None,
    verdict: str,
) -> str | None:
    """Why a verdict with a fixed ``--kn`` is not PASS when another kn would be: the fixed kn
    lies outside the certified interval (or None when that is not the reason)."""
    if kn is None or cert is None or verdict == "pass":
        return None
    lo, hi = cert
    if lo < kn <= hi:
        return None
    return (
        f"the fixed --kn {kn:g} is outside the certified kn interval ({lo:.6g}, {hi:.6g}] "
        "where (51), (52) and alpha > 1/(2 kn) hold; without --kn the check picks a kn in it"
    )
