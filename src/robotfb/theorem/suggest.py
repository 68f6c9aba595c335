"""Gains that satisfy Theorem 1's conditions, found by iterating on the (certified) bounds."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from robotfb.sim.build import Setup
from robotfb.theorem.conditions import check_gains
from robotfb.theorem.sampled import initial_z  # re-exported
from robotfb.theorem.verdict import GainCheck, Progress


@dataclass
class Suggestion:
    """Gains found by :func:`suggest_gains` and the check that confirms them (or not)."""

    gains: dict[str, float | list[float]]
    check: GainCheck
    iterations: int
    margin: float
    found: bool
    note: str

    def toml(self) -> str:
        """A ``[gains]`` table ready to paste into a configuration."""

        def val(v: Any) -> str:  # shortest text that reads back as the same float
            if isinstance(v, list):
                return "[" + ", ".join(repr(float(x)) for x in v) + "]"
            return repr(float(v))

        lines = [f"# gains suggested by robotfb check-gains --suggest (margin {self.margin:g})"]
        lines.append("[gains]")
        for k in ("alpha", "Ko1", "Ko3", "Kc"):
            lines.append(f"{k} = {val(self.gains[k])}")
        lines.append(f"# Ko2 = alpha (Ko1 - alpha I) = {val(self.gains['Ko2'])}, derived")
        return "\n".join(lines)


def with_gains(setup: Setup, gains: dict[str, Any]) -> Setup:
    """The same run with other gains."""
    from robotfb.sim.build import build

    data = setup.config.model_dump(exclude_unset=True)
    data["gains"] = {k: v for k, v in gains.items() if k != "Ko2"}
    return build(type(setup.config).model_validate(data))


def suggest_gains(
    setup: Setup,
    *,
    alphas: Sequence[float] | None = None,
    margin: float = 0.1,
    max_iter: int = 6,
    radius: float | None = None,
    sigma_floor: float | None = None,
    effort: float = 1.0,
    samples: int = 1000,
    seed: int = 0,
    progress: Progress | None = None,
) -> Suggestion:
    """Smallest gains satisfying every condition with a relative ``margin``, on upper bounds.

    For the configured alpha (or each of ``alphas``), iterate: bracket the bounds with the
    current gains, set ``kn = (1 + margin) / (2 alpha)`` and::

        Ko3_i = (1 + margin) (zeta_N1_i + zeta_N2_i / alpha)     (48), upper ends
        Ko2   = (1 + margin) alpha (alpha + kn rho_o^2)          (51),  Ko1 = Ko2/alpha + alpha
        Kc    = (1 + margin) (alpha + kn rho_c^2)                (52)

    with the *upper* ends of the brackets, until the check of the rounded gains PASSES. The
    bounds depend on the gains (rho_o on Kc, R on Ko1 and Kc through qh'(0)), so it may not
    settle; then ``found`` is False and ``note`` says why. Without certified bounds (upper ends
    infinite) nothing can be found.
    """
    tried = [setup.blocks.gains.alpha] if alphas is None else [float(a) for a in alphas]
    best: Suggestion | None = None
    for a in tried:
        sug = _for_alpha(
            setup, a, margin, max_iter, radius, sigma_floor, effort, samples, seed, progress
        )
        key = lambda s: (not s.found, max(np.max(s.gains["Kc"]), np.max(s.gains["Ko1"])))
        if best is None or key(sug) < key(best):
            best = sug
    assert best is not None
    return best


def _for_alpha(
    setup: Setup,
    alpha: float,
    margin: float,
    max_iter: int,
    radius: float | None,
    sigma_floor: float | None,
    effort: float,
    samples: int,
    seed: int,
    progress: Progress | None,
) -> Suggestion:
    g = setup.blocks.gains
    cur = _round(
        {"alpha": alpha, "Ko1": g.Ko1.tolist(), "Ko3": g.Ko3.tolist(), "Kc": g.Kc.tolist()}
    )
    if alpha != g.alpha:
        cur["Ko1"] = [max(k, alpha + 1e-3) for k in cur["Ko1"]]
        cur = _round(cur)
    k = 1.0 + margin
    kn = k / (2 * alpha)
    radii = []
    check: GainCheck | None = None
    for it in range(1, max_iter + 1):
        st = with_gains(setup, cur)
        if check is not None and radius is None:
            # the region of the new gains, before any bracketing: stop if it keeps growing
            lam = check.bounds["lambda_min(M)"].hi
            r_new = _radius_estimate(st, lam)
            if r_new > 1.5 * radii[0]:
                radii.append(r_new)
                break
        check = check_gains(
            st,
            radius=radius,
            kn=kn,
            sigma_floor=sigma_floor,
            effort=effort,
            sensitivity=False,
            samples=samples,
            seed=seed,
            progress=progress,
        )
        b = check.bounds
        radii.append(b["R"].hi)
        if check.holds:
            return Suggestion(
                cur, check, it, margin, True, f"every condition holds with kn = {kn:.4g}"
            )
        if check.region.get("invariance_certified") is False and all(
            r.holds for r in check.conditions
        ):  # invariance does not improve with the gains: V(0) does not decrease with them
            why = next((r for r in check.reasons if "invariance" in r), "")
            return Suggestion(
                cur, check, it, margin, False,
                f"every condition holds with kn = {kn:.4g}, but {why.removeprefix('forward ')}",
            )  # fmt: skip
        ro, rc = b["rho_o"].hi, b["rho_c"].hi
        if not (math.isfinite(ro) and math.isfinite(rc) and ro < 1e12):
            break
        z1 = check.region.get("zeta_N1_per_joint")
        z2 = check.region.get("zeta_N2_per_joint")
        ko3 = [k * (a[1] + b_[1] / alpha) for a, b_ in zip(z1, z2, strict=True)]
        cur = _round(
            {
                "alpha": alpha,
                "Ko1": float(k * alpha * (alpha + kn * ro**2) / alpha + alpha),
                "Ko3": ko3,
                "Kc": float(k * (alpha + kn * rc**2)),
            }
        )
    assert check is not None
    grow = len(radii) > 1 and radii[-1] > 1.5 * radii[0]
    if not grow and not math.isfinite(check.bounds["rho_o"].hi):
        why = "; ".join(check.reasons) or check.bounds["rho_o"].how
        return Suggestion(cur, check, it, margin, False, f"no upper bound of rho_o ({why})")
    note = f"no gains found in {it} iterations" + (
        f": the region grows with the gains (R {radii[0]:.3g} -> {radii[-1]:.3g}), because "
        "qh'(0) = y0 + Ko1 qt(0) + Kc q(0); start the observer at rest "
        '([initial] observer_init = "at-rest") or pass --radius'
        if grow
        else ""
    )
    return Suggestion(cur, check, max_iter, margin, False, note)


def _radius_estimate(setup: Setup, lam_min: float) -> float:
    """``R = sqrt(V(0) / lambda_1)`` of (53)-(54) in floats (for the growth test only)."""
    g = setup.blocks.gains
    z0, _ = initial_z(setup)
    n = setup.n
    m = z0.size - 3 * n
    e0, r0, qt0, s0 = z0[:m], z0[m : m + n], z0[m + n : m + 2 * n], z0[m + 2 * n :]
    xd = setup.blocks.trajectory.derivatives(0.0, 3)
    from robotfb.theorem.desired import joint_derivatives

    nd0 = joint_derivatives(setup.blocks.model, setup.initial.q0, xd[1], xd[2], xd[3])[1]
    v0 = 0.5 * (e0 @ e0 + r0 @ setup.blocks.model.mass(setup.initial.q0) @ r0 + qt0 @ qt0 + s0 @ s0)
    v0 += float(np.sum(g.Ko3 * np.abs(qt0)) - qt0 @ nd0)
    return math.sqrt(max(v0, 0.0) / (0.5 * min(1.0, lam_min)))


def _round(g: dict[str, Any]) -> dict[str, Any]:
    """Round up to 4 significant digits (rounding up keeps the conditions satisfied)."""

    def up(x: float) -> float:
        if x <= 0 or not math.isfinite(x):
            return x
        p = 10 ** (math.floor(math.log10(x)) - 3)
        return float(f"{math.ceil(x / p - 1e-9) * p:.4g}")  # k p with 4 digits, exactly

    out: dict[str, Any] = {}
    for key, v in g.items():
        if key == "Ko2":
            continue
        out[key] = (
            [up(float(x)) for x in v]
            if isinstance(v, list)
            else (float(v) if key == "alpha" else up(float(v)))
        )
    a = out["alpha"]
    out["Ko2"] = (
        [round(a * (k - a), 12) for k in out["Ko1"]]
        if isinstance(out["Ko1"], list)
        else round(a * (out["Ko1"] - a), 12)
    )
    return out
