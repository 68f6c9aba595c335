"""Local exponential stability of the *sampled* closed loop that is simulated, from its Floquet
multipliers (``robotfb stability``).

Theorem 1 covers the continuous-time loop. The loop that runs is a discrete-time system:
torque held over the sample period dt (zero-order hold), the observer discretised, the plant
integrated between samples. With a T-periodic desired motion and ``T = N dt`` it is an
N-periodic map ``s_{k+1} = F_k(s_k)``, ``F_{k+N} = F_k``; a periodic orbit of it is locally
exponentially stable when every Floquet multiplier -- eigenvalue of the monodromy matrix
``Phi = A_{N-1} ... A_0``, ``A_k = dF_k/ds`` along the orbit -- lies inside the unit circle,
and unstable when one lies outside (the discrete-time Floquet theorem, e.g. Bittanti &
Colaneri, *Periodic Systems: Filtering and Control*, Springer 2009, ch. 3; the linearisation
principle for maps, Khalil, *Nonlinear Systems*, 3rd ed., Thm. 4.7 and Exercise 4.58).
The Jacobians come from :mod:`robotfb.sim.linearize`, through the compiled driver's own step.

What is computed (every choice stated in :meth:`Stability.as_dict`):

- the loop runs from its configured start for ``settle`` seconds (default the configured
  duration) so that it is on (near) its orbit; the spectral radius ``rho`` of the transition
  matrix over the next window -- one period of ``xd`` (:func:`period_of`) -- is the verdict's
  number: ``rho < 1`` STABLE, ``rho >= 1`` UNSTABLE;
- when ``T / dt`` is not an integer (the paper's T = 20 pi s at any decimal dt) the sampled
  loop is not periodic; the same product over one period along the run is then a
  finite-horizon growth factor (the Lyapunov exponent over that window), and the output says
  so; likewise for an aperiodic ``xd`` over the window ``horizon`` (default: the duration);
- when the run diverges (a stop rule ends it) the loop is UNSTABLE at that dt; ``rho`` is then
  the growth of the transition matrix from the start to the stop;
- the window's *closure* ``max |s(end) - s(start)|`` (relative) says whether the run is on a
  periodic orbit: when it is not (e.g. an observer whose Sgn switches every period), ``rho``
  is the growth of perturbations along that run, not a Floquet multiplier.

:func:`max_dt` bisects the largest dt with ``rho < 1`` (doubling from the configured dt, then
geometric bisection), to set next to ``robotfb roa``'s empirical boundary.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from robotfb.config import RunConfig
from robotfb.sim import linearize as lz
from robotfb.sim import stop
from robotfb.sim.build import Setup, build
from robotfb.sim.engine import stop_cause

#: relative width at which :func:`max_dt` stops bisecting
DT_REL = 0.01
#: :func:`max_dt` does not go beyond this fraction of the period (or of the horizon)
DT_MAX_FRACTION = 0.1
#: :func:`max_dt`'s work limit: the checks after the first simulate at most this many times
#: the first check's samples (settle + window). A check at dt / 2 costs twice the samples, so
#: from an unstable dt the search goes down to about dt / 8 (halving from a stable dt and the
#: bisection cost less than the first check each); before this limit, an unstable loop with
#: a long run searched down to dt / 1024, 2046 times the first check (hours)
DT_MAX_WORK = 16.0


def period_of(traj: Any) -> float | None:
    """The period of a desired motion, s, or None (aperiodic or unknown): sinusoids with
    angular frequencies ``omega`` (their common period), or a ``period`` option (one, or one
    per axis: their common multiple)."""
    from robotfb.theorem.certified import common_period

    opts = getattr(traj, "options", None)
    omega = getattr(opts, "omega", None)
    if omega is not None:
        p = common_period(tuple(float(w) for w in omega))
        return p if p else None
    per = getattr(opts, "period", None)
    if per is None:
        return None
    pers = per if isinstance(per, tuple | list) else (per,)
    return common_period(tuple(2 * math.pi / float(p) for p in pers)) or None


@dataclass
class Stability:
    """The sampled-loop check at one dt (module docstring). ``log10_rho`` is log10 of the
    spectral radius of the transition matrix over ``window`` (s); ``top`` the log10 of its
    largest few multipliers' moduli."""

    dt: float
    verdict: str
    log10_rho: float
    window: tuple[float, float]
    samples: int
    periodic: bool
    period: float | None
    note: str
    top: list[float] = field(default_factory=list)
    stopped: str | None = None
    #: ``max |s(end) - s(start)| / (1 + max |s(start)|)`` over the window: ~0 on a periodic
    #: orbit (NaN when the run stopped)
    closure: float = math.nan

    @property
    def rho(self) -> float:
        """The spectral radius (inf when it overflows a float)."""
        return 10.0**self.log10_rho if self.log10_rho < 300 else math.inf

    @property
    def stable(self) -> bool:
        """True for STABLE."""
        return self.verdict == "STABLE"

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready fields, with the method's choices."""
        return {
            "dt": self.dt,
            "verdict": self.verdict,
            "spectral_radius": self.rho,
            "log10_spectral_radius": self.log10_rho,
            "window_s": list(self.window),
            "samples": self.samples,
            "periodic_in_samples": self.periodic,
            "period_s": self.period,
            "largest_multipliers_log10": self.top,
            "stopped": self.stopped,
            "orbit_closure": None if math.isnan(self.closure) else self.closure,
            "note": self.note,
            "method": (
                "Jacobian of the compiled one-sample map by central differences (step "
                f"{lz.REL_STEP:g} (1 + |s_j|)), product over the window; sensor without noise "
                "and quantization"
            ),
        }


def _samples_per_period(period: float, dt: float) -> tuple[int, bool]:
    """``(N, exact)``: samples in one period and whether ``period / dt`` is an integer (to
    1e-9 relative; the period is 2 pi / w, so it is never exact for a decimal dt and w)."""
    ratio = period / dt
    n = max(round(ratio), 1)
    return n, abs(ratio - n) <= 1e-9 * ratio


def check(
    setup: Setup,
    *,
    settle: float | None = None,
    horizon: float | None = None,
    progress: Callable[[float], None] | None = None,
) -> Stability:
    """Linearise the sampled loop of ``setup`` at its dt (module docstring).

    Parameters
    ----------
    setup : Setup
        The run (its dt, gains, observer discretisation, integrator, torque limit).
    settle : float, optional
        Time run before the window, s (default: the configured duration).
    horizon : float, optional
        Window for an aperiodic ``xd``, s (default: the configured duration).
    progress : callable, optional
        Called with the completed fraction of the window.

    Raises
    ------
    robotfb.errors.ConfigError
        For a delay or a block without compiled kernels (:func:`robotfb.sim.linearize.loop_of`).
    """
    sim = setup.config.simulation
    dt = float(sim.dt)
    settle = float(sim.duration if settle is None else settle)
    period = period_of(setup.blocks.trajectory)
    if period is not None:
        n_win, exact = _samples_per_period(period, dt)
        what = (
            "monodromy over one period of xd: Floquet multipliers"
            if exact
            else f"one period of xd is {period / dt:.6g} samples, not an integer: the sampled "
            "loop is not periodic; transition matrix over one period along the run (a "
            "finite-horizon growth factor)"
        )
    else:
        exact = False
        h = float(sim.duration if horizon is None else horizon)
        n_win = max(round(h / dt), 1)
        what = f"aperiodic xd: transition matrix over the finite horizon {h:g} s along the run"
    loop = lz.loop_of(setup)
    k_settle = round(settle / dt)
    code = lz.run_to(loop, k_settle)
    stopped = None
    closure = math.nan
    if code == stop.OK:
        s0 = lz.state(loop)
        tr = lz.transition_over(loop, n_win, progress)
        if tr.code == stop.OK:
            s1 = lz.state(loop)
            closure = float(np.abs(s1 - s0).max() / (1.0 + np.abs(s0).max()))
    else:  # diverged before the window: the growth from the start to the stop
        k_stop = int(loop.X.cnt[3])
        loop = lz.loop_of(setup)
        tr = lz.transition_over(loop, max(k_stop, 1), progress)
        what = "the run diverged before the window: transition matrix from the start to the stop"
    if tr.code != stop.OK:
        c = tr.code - lz.PERTURBED if tr.code >= lz.PERTURBED else tr.code
        X = loop.X
        cause = stop_cause(stop.RULES[c], setup, q=X.q, v=X.v, tau=X.tau, value=X.info[0],
                           sigma_min=X.info[1])  # fmt: skip
        side = " (of a perturbed step)" if tr.code >= lz.PERTURBED else ""
        stopped = f"stopped at t = {tr.k_end * dt:.6g} s{side}: {cause}"
    elif code != stop.OK:
        X = loop.X
        stopped = f"stopped at t = {int(X.cnt[3]) * dt:.6g} s"
    lr = tr.log_rho() / math.log(10) if tr.k_end > tr.k0 else math.inf
    top = tr.multipliers() if tr.k_end > tr.k0 else []
    verdict = "STABLE" if stopped is None and lr < 0 else "UNSTABLE"
    return Stability(
        dt, verdict, lr, (tr.k0 * dt, tr.k_end * dt), tr.k_end - tr.k0, exact, period, what,
        top, stopped, closure,
    )  # fmt: skip


def with_dt(cfg: RunConfig, dt: float) -> RunConfig:
    """``cfg`` at another sample period ``dt`` > 0, s."""
    return cfg.model_copy(update={"simulation": cfg.simulation.model_copy(update={"dt": dt})})


def max_dt(
    cfg: RunConfig,
    source: str | None = None,
    *,
    settle: float | None = None,
    rel: float = DT_REL,
    first: Stability | None = None,
) -> dict[str, Any]:
    """The largest dt with ``rho < 1`` by doubling then geometric bisection from the configured
    dt, up to :data:`DT_MAX_FRACTION` of the period (module docstring).

    Returns
    -------
    dict
        ``dt_stable`` (s, None when none was found down to dt / 1024), ``dt_unstable`` (s,
        None when none up to the limit), ``log10_rho`` at both, ``checks``.
    """
    dt0 = float(cfg.simulation.dt)
    cache: dict[float, Stability] = {} if first is None else {dt0: first}
    work = [0.0]  # samples simulated by the checks after the first, in first-check units
    limited: list[float] = []

    def affordable(dt: float) -> bool:
        """Whether a check at ``dt`` stays within :data:`DT_MAX_WORK` (else noted)."""
        if dt in cache:
            return True
        cost = dt0 / dt  # samples scale as 1 / dt
        if work[0] + cost > DT_MAX_WORK:
            limited.append(dt)
            return False
        work[0] += cost
        return True

    def at(dt: float) -> Stability:
        if dt not in cache:
            cache[dt] = check(build(with_dt(cfg, dt), source), settle=settle)
        return cache[dt]

    base = at(dt0)
    per = base.period or float(cfg.simulation.duration)
    top = DT_MAX_FRACTION * per
    lo: float | None
    hi: float | None
    if base.stable:
        lo, hi = dt0, None
        while hi is None and lo * 2 <= top:
            nxt = lo * 2
            if at(nxt).stable:
                lo = nxt
            else:
                hi = nxt
    else:
        lo, hi = None, dt0
        while lo is None and hi > dt0 / 1024:
            nxt = hi / 2
            if not affordable(nxt):
                break
            if at(nxt).stable:
                lo = nxt
            else:
                hi = nxt
    if lo is not None and hi is not None:
        while hi / lo > 1 + rel:
            mid = math.sqrt(lo * hi)
            if not affordable(mid):
                break
            if at(mid).stable:
                lo = mid
            else:
                hi = mid
    return {
        "dt_stable": lo,
        "dt_unstable": hi,
        "log10_rho_stable": None if lo is None else cache[lo].log10_rho,
        "log10_rho_unstable": None if hi is None else cache[hi].log10_rho,
        "unstable_as": None if hi is None else (cache[hi].stopped or "rho >= 1"),
        "checks": len(cache),
        "rel": rel if not limited or lo is None else hi / lo - 1,
        "work_limit": (
            None
            if not limited
            else f"stopped at the work limit ({DT_MAX_WORK:g}x the first check's samples) "
            f"before dt = {limited[0]:.4g} s"
        ),
    }
