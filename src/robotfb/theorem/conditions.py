"""Theorem 1's sufficient gain conditions (48), (51), (52), alpha > 1/(2 kn): a sound verdict.

Every bound enters as a bracket ``[lower, upper]`` saying how it was obtained:

* ``zeta_N1_i = sup |qd_i''|``, ``zeta_N2_i = sup |qd_i'''|`` over one period of ``xd``, for (48)
  ``Ko3_i >= zeta_N1_i + zeta_N2_i / alpha``;
* the region ``||z|| <= R`` of (53)-(54): ``V = 1/2 e'e + 1/2 r'M r + 1/2 qt'qt + 1/2 s's + P``,
  ``P(0) = zeta_P`` (47), ``lambda_1 = 1/2 min(1, min_q lambda_min(M))``, ``R = sqrt(V(0) /
  lambda_1)``; intersected with the inverse-kinematics branch of ``qd`` and Assumption 1's floor
  ``sigma_min(J(q)) >= sigma_floor`` (default: the smallest of sigma_min(J) at q(0) and along
  the desired path, so the region contains both);
* ``rho_o = sup ||Nb|| / ||z||`` (44), ``rho_c = sup ||Omega2|| / ||z||`` (34) over the region.

The verdict is PASS only when every condition holds with the upper ends (some kn satisfies
(51), (52) and alpha > 1/(2 kn) with the upper bounds of rho), FAIL when a condition fails
already with the lower ends (no kn works even with the lower bounds; the lower bounds are values
at admissible states, reported as witnesses), INCONCLUSIVE otherwise, and NOT APPLICABLE when
the theorem's assumptions do not hold (a ``[model]`` that differs from the plant). Certified
brackets come from :mod:`robotfb.theorem.certified` (planar arm, sinusoidal trajectory, model =
plant); for other robots the rho are sampled (:mod:`robotfb.theorem.sampled`: lower bounds
only), so the verdict is at best INCONCLUSIVE. The conditions are sufficient, not necessary.
"""

from __future__ import annotations

import time
import warnings

import numpy as np

from robotfb.sim.build import Setup
from robotfb.theorem.check_region import certified_check, certified_reason, sampled_check
from robotfb.theorem.verdict import GainCheck, Progress, decide, kn_interval

__all__ = ["GainCheck", "check_gains", "decide", "kn_interval"]


def not_applicable(setup: Setup) -> str | None:
    """Why Theorem 1 does not apply to the run (or None)."""
    cfg = setup.config
    ctrl = setup.blocks.controller
    if not getattr(ctrl, "theorem", False):
        if ctrl.name == "paper":
            return (
                f"controller 'paper' with its null-space term (the arm is redundant: {ctrl.m} "
                f"task coordinates, {ctrl.n} joints): Theorem 1 assumes a square J and covers "
                "(37) without it (controller.null_space = false gives (37), still not square)"
            )
        return f"controller {ctrl.name!r}: Theorem 1 covers the paper's controller (37) only"
    if cfg.model is not None and setup.blocks.model is not setup.blocks.plant:
        same = (
            type(setup.blocks.model) is type(setup.blocks.plant)
            and setup.blocks.model.options == setup.blocks.plant.options
        )
        if not same:
            return (
                "the controller's [model] differs from the plant: Theorem 1 assumes the "
                "model-based terms of (37) are exact"
            )
    return None


def check_gains(
    setup: Setup,
    *,
    samples: int = 2000,
    seed: int = 0,
    radius: float | None = None,
    kn: float | None = None,
    sigma_floor: float | None = None,
    effort: float = 1.0,
    sensitivity: bool = True,
    progress: Progress | None = None,
    tol: float | None = None,
) -> GainCheck:
    """Evaluate every condition of Theorem 1 for a built run (see the module docstring).

    Parameters
    ----------
    setup : Setup
        The run (robot, trajectory, gains, initial conditions).
    samples, seed : int
        Random states of the sampled estimates (robots without certified bounds).
    radius : float, optional
        Region radius R; default from (53)-(54).
    kn : float, optional
        Fix the damping constant of (58); default: any kn that works.
    sigma_floor : float, optional
        Assumption 1's floor on sigma_min(J), m/rad; default: min over q(0) and the path.
    effort : float
        Scales the branch-and-bound box budgets (1: about 10 s on a quiet machine).
    sensitivity : bool
        Also bracket rho_c with the floor doubled and halved (certified path).
    progress : callable, optional
        ``progress(label, done, total)``.
    tol : float, optional
        Relative tolerance of the branch-and-bound on rho_c and rho_o (default: 2e-3 and 1e-2
        divided by ``effort``).
    """
    t0 = time.perf_counter()
    g = setup.blocks.gains
    reason = not_applicable(setup)
    if reason is not None:
        return GainCheck("not applicable", [reason], "none", g.as_dict())
    why = certified_reason(setup)
    with np.errstate(all="ignore"), warnings.catch_warnings():
        # inf and NaN are expected inside the enclosures (boxes touching a singularity) and
        # are handled there; no RuntimeWarning may reach the user
        warnings.simplefilter("ignore", RuntimeWarning)
        if why is None:
            out = certified_check(
                setup,
                radius=radius,
                kn=kn,
                sigma_floor=sigma_floor,
                effort=effort,
                sensitivity=sensitivity,
                progress=progress,
                tol=tol,
            )
        else:
            out = sampled_check(
                setup,
                why,
                samples=samples,
                seed=seed,
                radius=radius,
                kn=kn,
                sigma_floor=sigma_floor,
            )
    out.seconds = time.perf_counter() - t0
    return out
