"""An empirical region of attraction, next to Theorem 1's radius, and the largest sample period
that still converges.

Samples: offsets drawn uniformly (seeded) in a box around the configured start, of

* ``q0``   the robot's initial position q(0) (rad; half-width default 0.3);
* ``qh0``  the observer's initial estimate qh(0) (rad; default 1.0): the observation error
  qt(0) = q(0) - qh(0) of (26);
* ``dqh0`` the observer's initial velocity estimate qh'(0) (rad/s; default 5), for the paper's
  model-free observer only: by (24) qh'(0) = y(0) + Ko1 qt(0) + Kc q(0), so the offset is
  added to y(0).

When qh0 or dqh0 are sampled the observer starts from explicit values (the base start's qh(0),
y(0), e.g. those of ``observer_init = "at-rest"``, plus the offsets); when only q0 is, the
base's observer rule is kept (an at-rest observer starts at rest at the sampled q(0)).

Each run is classified as ``converged`` (completed, and over the last ``tail`` fraction of the
run max |e| <= tol and max |qt| <= tol, in m or rad), ``stopped`` (a stop rule ended it) or
``bounded`` (completed without meeting the tolerance). ``||z(0)||`` is the norm of the initial
z = [e; r; qt; s] of (35). The empirical radius is the largest r such that every sample with
``||z(0)|| <= r`` converged: an estimate from the samples (a sample just beyond it did not
converge), to set next to the theorem's sufficient radius R of (53)-(54) from check-gains.

The sample-period boundary: from the configured dt (which must converge), dt is doubled until
a run does not converge, then bisected (geometric middle) until the two ends are within
``rel`` of each other. It assumes one boundary between them; a large dt can also fail the
tolerance through the tracking floor that grows with dt, and the reported cause says which.

Ctrl-C (``stop``) ends the sampling between groups of runs sized to take about a quarter of a
second; the samples classified so far are the region (``interrupted`` is set), and the theorem
check and the dt boundary are skipped.
"""

from __future__ import annotations

import contextlib
import copy
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from robotfb.errors import RobotfbError
from robotfb.explore.spec import Base
from robotfb.theorem.sampled import initial_z

__all__ = ["Region", "classify", "dt_limit", "initial_z", "region", "start_config"]

WIDTHS = {"q0": 0.3, "qh0": 1.0, "dqh0": 5.0}
UNITS = {"q0": "rad", "qh0": "rad", "dqh0": "rad/s"}
#: the largest half-width of ``--vary-initial`` (rad or rad/s): beyond it the sampled starts'
#: ||z(0)|| overflow to inf, and the empirical radius with them (issue 25)
MAX_WIDTH = 1e6


def parse_initial(texts: Sequence[str]) -> list[tuple[str, float]]:
    """``KEY`` or ``KEY=WIDTH`` flags into (key, half-width) pairs.

    Raises
    ------
    RobotfbError
        For an unknown key or a bad width.
    """
    out: list[tuple[str, float]] = []
    for text in texts or ["qh0"]:
        key, sep, w = text.partition("=")
        key = key.strip()
        if key not in WIDTHS:
            raise RobotfbError(
                f"--vary-initial {text}: KEY must be one of {', '.join(WIDTHS)} (optionally =WIDTH)"
            )
        try:
            width = float(w) if sep else WIDTHS[key]
        except ValueError:
            raise RobotfbError(f"--vary-initial {text}: WIDTH must be a number") from None
        if not (math.isfinite(width) and width > 0):
            raise RobotfbError(f"--vary-initial {text}: WIDTH must be > 0")
        if width > MAX_WIDTH:
            raise RobotfbError(
                f"--vary-initial {text}: WIDTH must be at most {MAX_WIDTH:g} {UNITS[key]}"
            )
        if key in (k for k, _ in out):
            raise RobotfbError(f"--vary-initial {key} is given twice")
        out.append((key, width))
    return out


def start_config(base: Base, offsets: dict[str, np.ndarray]) -> dict[str, Any]:
    """The base configuration with the initial offsets applied (see the module docstring)."""
    data = copy.deepcopy(base.data)
    init = data.setdefault("initial", {})
    vec = {k: np.asarray(base.vectors[f"initial.{k}"]) for k in ("q0", "qh0", "y0")}
    if "q0" in offsets:
        init["q0"] = (vec["q0"] + offsets["q0"]).tolist()
    if "qh0" in offsets or "dqh0" in offsets:
        init["observer_init"] = "given"
        init["qh0"] = (vec["qh0"] + offsets.get("qh0", 0.0)).tolist()
        init["y0"] = (vec["y0"] + offsets.get("dqh0", 0.0)).tolist()
    return data


def classify(res: Any, tol: float, tail: float) -> str:
    """``converged`` / ``stopped`` / ``bounded`` (see the module docstring)."""
    if not res.completed:
        return "stopped"
    t = res.t
    window = t >= t[-1] - tail * (t[-1] - t[0])
    e = np.linalg.norm(res.e[window], axis=1)
    qt = np.linalg.norm(res.q[window] - res.qh[window], axis=1)
    ok = bool(np.all(np.isfinite(e))) and e.max() <= tol and qt.max() <= tol
    return "converged" if ok else "bounded"


@dataclass
class Region:
    """The samples of an empirical region of attraction and what they show."""

    keys: list[tuple[str, float]]
    offsets: np.ndarray  # (samples, len(keys) * n)
    z0: np.ndarray
    status: list[str]
    messages: list[str]
    base_z0: float
    tol: float
    tail: float
    theorem_radius: float | None = None
    theorem_radius_hi: float | None = None
    theorem_verdict: str = "not checked"
    dt: dict[str, Any] | None = None
    plane: np.ndarray | None = None  # (samples, 2): the map's coordinates
    plane_labels: tuple[str, str] = ("", "")
    interrupted: bool = False

    def counts(self) -> dict[str, int]:
        """Samples per class."""
        kinds = ("converged", "bounded", "stopped", "refused", "failed")
        return {s: self.status.count(s) for s in kinds}

    def first_failure(self) -> str | None:
        """The message of the first sample a plugin failed on (status ``failed``), or None."""
        return next(
            (m for s, m in zip(self.status, self.messages, strict=True) if s == "failed"), None
        )

    def radius(self) -> tuple[float, float | None]:
        """(largest ||z(0)|| with every sample up to it converged, smallest non-converged)."""
        order = np.argsort(self.z0)
        r_ok, r_fail = 0.0, None
        for i in order:
            if self.status[i] != "converged":
                r_fail = float(self.z0[i])
                break
            r_ok = float(self.z0[i])
        return r_ok, r_fail

    def as_dict(self) -> dict[str, Any]:
        """Plain values for JSON."""
        r_ok, r_fail = self.radius()
        return {
            "samples": len(self.status),
            "vary_initial": {k: w for k, w in self.keys},
            "counts": self.counts(),
            "tolerance": self.tol,
            "tail_fraction": self.tail,
            "base_z0_norm": self.base_z0,
            "empirical_radius": r_ok,
            "first_not_converged_z0_norm": r_fail,
            "theorem_radius": self.theorem_radius,
            "theorem_radius_hi": self.theorem_radius_hi,
            "theorem_verdict": self.theorem_verdict,
            "dt_boundary": self.dt,
            "interrupted": self.interrupted,
            "points": [
                {"offset": o.tolist(), "z0_norm": float(z), "status": s}
                for o, z, s in zip(self.offsets, self.z0, self.status, strict=True)
            ],
        }


def _plane(
    base: Base, keys: list[tuple[str, float]], offsets: np.ndarray
) -> tuple[np.ndarray, tuple[str, str]]:
    """The 2-D map's coordinates: the first sampled quantity's first two elements, as q(0)
    (rad), qt(0) = q(0) - qh(0) (rad) or the offset of qh'(0) (rad/s)."""
    n = base.n
    cols = {k: offsets[:, j * n : (j + 1) * n] for j, (k, _) in enumerate(keys)}
    q0 = np.asarray(base.vectors["initial.q0"]) + cols.get("q0", 0.0)
    key = keys[0][0]
    if key == "q0":
        xy, name = q0, "q{}(0) [rad]"
    elif key == "qh0":
        xy, name = q0 - (np.asarray(base.vectors["initial.qh0"]) + cols["qh0"]), "qt{}(0) [rad]"
    else:
        xy, name = cols["dqh0"], "offset of qh'{}(0) [rad/s]"
    xy = np.broadcast_to(xy, (len(offsets), n))
    if n == 1:
        return np.c_[xy[:, 0], np.zeros(len(xy))], (name.format(1), "-")
    return np.ascontiguousarray(xy[:, :2]), (name.format(1), name.format(2))


def _z0(setup: Any) -> float:
    return float(np.linalg.norm(initial_z(setup)[0]))


def _run(runs: Sequence[Any], tol: float, tail: float) -> list[tuple[str, str]]:
    """Classify runs (configuration dicts or built setups, through
    :func:`robotfb.sim.batch.run_many`): (status, message) each."""
    from robotfb.sim.batch import run_many

    out: list[tuple[str, str]] = []
    for start in range(0, len(runs), 32):
        for r in run_many(runs[start : start + 32]):
            if isinstance(r, RobotfbError):  # a plugin failing is "failed", not a refusal
                failed = type(r).__name__ == "PluginError"
                out.append(("failed" if failed else "refused", str(r)))
            else:
                out.append((classify(r, tol, tail), r.stop_cause or ""))
    return out


def region(
    data: dict[str, Any],
    initial: Sequence[str] = (),
    *,
    samples: int = 200,
    seed: int = 0,
    tol: float = 1e-3,
    tail: float = 0.2,
    theorem_samples: int = 500,
    theorem_effort: float | None = None,
    dt_boundary: bool = True,
    rel: float = 0.02,
    source: str | None = None,
    progress: Callable[[int, int], None] | None = None,
    stop: Callable[[], bool] = lambda: False,
) -> Region:
    """Sample initial errors, classify the runs, and compare with the theorem's radius.

    Parameters
    ----------
    data : dict
        The base configuration.
    initial : sequence of str
        ``--vary-initial KEY[=WIDTH]`` (default ``qh0``).
    samples, seed : int
        Number of samples and their seed.
    tol : float
        Convergence tolerance on |e| and |qt| over the tail, m or rad.
    tail : float
        Fraction of the run at its end where the tolerance must hold.
    theorem_samples : int
        ``--samples`` of check-gains for R (0: skip the check).
    theorem_effort : float, optional
        The check's work budget where it has one (default: the check's own default).
    dt_boundary : bool
        Also bisect the largest converging sample period.
    rel : float
        Relative width at which the bisection stops.
    stop : callable
        Polled between groups of runs; True ends the sampling (module docstring). A ``hard()``
        context manager of it, when it has one, guards the theorem check.

    Raises
    ------
    RobotfbError
        For invalid flags or an invalid base configuration.
    """
    from robotfb.config import parse_config
    from robotfb.errors import ConfigError
    from robotfb.sim.build import build

    if not 1 <= samples <= 1_000_000:
        raise RobotfbError(f"--samples must be in 1..1000000 (got {samples})")
    if not (tol > 0 and math.isfinite(tol)):  # inf: every bounded run would "converge"
        raise RobotfbError(f"--tol must be a finite number > 0 (got {tol})")
    if not 0 < tail <= 1:
        raise RobotfbError(f"--tail must be in (0, 1] (got {tail})")
    from robotfb.explore.spec import check_seed
    from robotfb.explore.theorem import check_effort, check_samples

    check_seed(seed, "--sample-seed")
    check_samples(theorem_samples, "--theorem-samples", zero=True)
    check_effort(theorem_effort, "--theorem-effort")
    keys = parse_initial(initial)
    base = Base.of(data, source)
    setup = base.setup
    if any(k == "dqh0" for k, _ in keys) and setup.blocks.observer.name != "model-free":
        raise RobotfbError(
            "--vary-initial dqh0 needs the model-free observer (its y(0) sets qh'(0) by (24))"
        )
    n = base.n
    rng = np.random.default_rng(seed)
    widths = np.concatenate([np.full(n, w) for _, w in keys])
    offsets = rng.uniform(-1.0, 1.0, (samples, widths.size)) * widths
    z0: list[float] = []
    status, messages = [], []
    start, size, interrupted = 0, 2, False
    while start < samples:
        if stop():
            interrupted = True
            break
        t0 = time.perf_counter()
        runs: list[Any] = []  # each sample built once: its z(0), then its run
        for row in offsets[start : start + size]:
            off = {k: row[j * n : (j + 1) * n] for j, (k, _) in enumerate(keys)}
            cfg = start_config(base, off)
            try:
                built = build(parse_config(cfg))
            except ConfigError:
                z0.append(math.nan)
                runs.append(cfg)  # refused again by run_many, with its message
                continue
            z0.append(_z0(built))
            runs.append(built)
        part = _run(runs, tol, tail)
        status += [s for s, _ in part]
        messages += [m for _, m in part]
        start += len(runs)
        per_run = (time.perf_counter() - t0) / max(len(runs), 1)  # groups of about 0.25 s
        size = int(min(max(0.25 / max(per_run, 1e-6), 1), 64))
        if progress is not None:
            progress(len(status), samples)
    offsets = offsets[: len(status)]
    z = np.array(z0[: len(status)], dtype=float)
    z[np.isnan(z)] = np.inf
    reg = Region(keys, offsets, z, status, messages, _z0(setup), tol, tail)
    reg.plane, reg.plane_labels = _plane(base, keys, offsets)
    reg.interrupted = interrupted
    hard = getattr(stop, "hard", contextlib.nullcontext)
    try:
        if theorem_samples > 0 and not stop():
            from robotfb.explore.theorem import theorem

            with hard():
                th = theorem(setup, samples=theorem_samples, effort=theorem_effort)
            reg.theorem_radius, reg.theorem_verdict = th.radius, th.label
            reg.theorem_radius_hi = th.radius_hi
        if dt_boundary and not stop():
            reg.dt = dt_limit(base, tol, tail, rel, stop)
    except KeyboardInterrupt:
        pass
    reg.interrupted = reg.interrupted or bool(stop())
    return reg


def dt_limit(
    base: Base, tol: float = 1e-3, tail: float = 0.2, rel: float = 0.02,
    stop: Callable[[], bool] = lambda: False,
) -> dict[str, Any] | None:  # fmt: skip
    """The largest sample period that converges, by doubling then bisection (module docstring).

    Returns
    -------
    dict
        ``dt_converges`` (s), ``dt_fails`` (s, None if no failure up to a tenth of the run),
        ``fails_as`` (status and cause of the failing run), ``Ko1_dt`` (max Ko1 x dt_converges),
        ``runs`` (number of runs); None when ``stop`` ended it.
    """
    data = base.data
    sim = data.get("simulation", {})
    dt0 = float(sim.get("dt", 1e-3))
    duration = float(sim.get("duration", 60.0))

    def trial(dt: float) -> tuple[str, str]:
        d = copy.deepcopy(data)
        d.setdefault("simulation", {})["dt"] = dt
        return _run([d], tol, tail)[0]

    runs = 1
    st = trial(dt0)
    if st[0] != "converged":
        return {"dt_converges": None, "dt_fails": dt0, "fails_as": list(st), "runs": runs,
                "note": "the configured dt does not converge"}  # fmt: skip
    lo, hi, fail = dt0, None, st
    while True:  # double dt until a run fails, then bisect (geometric middle)
        if hi is None:
            nxt = lo * 2
            if nxt > duration / 10:
                break
        elif hi / lo > 1 + rel:
            nxt = math.sqrt(lo * hi)
        else:
            break
        if stop():
            return None
        runs += 1
        st = trial(nxt)
        if st[0] == "converged":
            lo = nxt
        else:
            hi, fail = nxt, st
    ko1 = base.vectors["gains.Ko1"]
    return {
        "dt_converges": lo,
        "dt_fails": hi,
        "fails_as": list(fail) if hi is not None else None,
        "Ko1_dt": float(np.max(ko1)) * lo,
        "runs": runs,
    }
