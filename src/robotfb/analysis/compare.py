"""Compare velocity observers on one scenario: same robot, trajectory, gains and sensing.

The paper's ``model-free`` observer is the baseline row; each named observer is run on the same
configuration with only ``[observer]`` replaced (options from ``[observers.NAME]``). With
``seeds > 1`` each observer is run with the sensing seeds ``seed, seed + 1, ...`` and every
metric is reported as mean and standard deviation over the seeds.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from robotfb.config import RunConfig
from robotfb.errors import ConfigError, RobotfbError
from robotfb.sim.batch import run_many
from robotfb.sim.build import build
from robotfb.sim.result import SimResult

BASELINE = "model-free"
KEYS = (
    "rms_abs_e_transient",
    "rms_abs_e_rest",
    "final_abs_e",
    "max_velocity_error",
    "rms_velocity_error",
    "max_abs_tau",
    "rms_tau",
    "tau_tv_per_s",
    "wall_time",
)


@dataclass
class ObserverRow:
    """Results of one observer over the seeds."""

    name: str
    settings: dict[str, Any]
    runs: list[dict[str, Any]] = field(default_factory=list)
    result: SimResult | None = None  # the first seed's run, for plots
    #: over the seeds: |e(t)| and |qh'(t) - q'(t)|'s sum, min and max, for the plot's band
    #: (memory flat in the number of seeds)
    band: Band = field(default_factory=lambda: Band())
    error: str | None = None  # the observer could not be built for this scenario

    @property
    def diverged(self) -> list[dict[str, Any]]:
        """The runs a stop rule ended: seed, time and cause."""
        return [
            {"seed": r["seed"], "stop_time": r["stop_time"], "stop_cause": r["stop_cause"]}
            for r in self.runs
            if not r["completed"]
        ]

    def summary(self) -> dict[str, Any]:
        """Mean and standard deviation of every metric over the seeds (NaN-aware)."""
        out: dict[str, Any] = {"observer": self.name, "seeds": len(self.runs)}
        for k in KEYS:
            vals = np.array([r.get(k, np.nan) for r in self.runs], dtype=float)
            finite = vals[np.isfinite(vals)]
            out[k] = float(finite.mean()) if finite.size else float("nan")
            out[k + "_std"] = float(finite.std()) if finite.size > 1 else 0.0
        out["diverged"] = self.diverged
        out["error"] = self.error
        return out


class Band:
    """Running sum, min and max of two curves over the seeds, on the shortest time grid."""

    def __init__(self) -> None:
        self.count = 0
        self.t: np.ndarray | None = None
        self.sum: list[np.ndarray] = []
        self.lo: list[np.ndarray] = []
        self.hi: list[np.ndarray] = []

    def add(self, t: np.ndarray, *ys: np.ndarray) -> None:
        """Add one seed's curves ``ys`` sampled at ``t``."""
        if self.t is None:
            self.t = np.array(t, dtype=float)
            self.sum = [np.array(y, dtype=float) for y in ys]
            self.lo = [np.array(y, dtype=float) for y in ys]
            self.hi = [np.array(y, dtype=float) for y in ys]
            self.count = 1
            return
        m = min(len(self.t), len(t))
        self.t = self.t[:m]
        for i, y in enumerate(ys):
            self.sum[i] = self.sum[i][:m] + y[:m]
            self.lo[i] = np.minimum(self.lo[i][:m], y[:m])
            self.hi[i] = np.maximum(self.hi[i][:m], y[:m])
        self.count += 1

    def of(self, i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """t, mean, min and max of curve ``i``."""
        assert self.t is not None
        return self.t, self.sum[i] / self.count, self.lo[i], self.hi[i]


def observer_config(cfg: RunConfig, name: str) -> RunConfig:
    """``cfg`` with its observer replaced by ``name`` (options from ``[observers.NAME]``)."""
    data = cfg.model_dump(exclude_unset=True)
    own = cfg.observer.options if name == cfg.observer.name else {}
    data["observer"] = {"name": name, **own, **cfg.observers.get(name, {})}
    return RunConfig.model_validate(data)


def compare(
    cfg: RunConfig,
    names: list[str],
    *,
    seeds: int = 1,
    source: str | None = None,
    progress: Callable[[str, int], None] | None = None,
    stop: Callable[[], bool] = lambda: False,
) -> list[ObserverRow]:
    """Run the baseline and each observer in ``names`` (deduplicated, baseline first).

    The seeds of an observer are built and run :data:`GROUP` at a time (memory flat in the
    number of seeds: only the metrics, the first seed's result and the plot's band are kept).
    A run that raises ends its observer's row with the error (``error``: ``failed: ...``).
    ``stop`` is polled between groups: True (Ctrl-C) returns the rows so far, the last one with
    the seeds it ran.
    """
    order = [BASELINE] + [n for n in dict.fromkeys(names) if n != BASELINE]
    rows: list[ObserverRow] = []
    base_seed = cfg.sensing.seed
    for name in order:
        if stop():
            break
        ocfg = observer_config(cfg, name)
        row: ObserverRow | None = None
        for k in range(0, seeds, GROUP):
            if stop():
                break
            try:
                setups = []
                for i in range(k, min(k + GROUP, seeds)):
                    data = ocfg.model_dump(exclude_unset=True)
                    data.setdefault("sensing", {})["seed"] = base_seed + i
                    setups.append(build(RunConfig.model_validate(data), source))
            except ConfigError as exc:  # e.g. an observer that refuses this sample period
                row = row or ObserverRow(name, {})
                row.error = str(exc)
                break
            if row is None:
                row = ObserverRow(name, setups[0].blocks.observer.describe())
            try:
                results = run_many(setups)
            except Exception as exc:  # a run raised (a plugin's step): this row's error
                row.error = f"failed: {type(exc).__name__}: {exc}"
                break
            del setups
            for i, res in enumerate(results, start=k):
                if isinstance(res, RobotfbError):
                    raise res
                m = res.metrics()
                m["seed"] = base_seed + i
                row.runs.append(m)
                if row.result is None:
                    row.result = res
                row.band.add(
                    res.t, np.linalg.norm(res.e, axis=1), np.linalg.norm(res.dqh - res.dq, axis=1)
                )
                if progress is not None:
                    progress(name, i)
            del results
        if row is not None:
            rows.append(row)
    return rows


GROUP = 8
"""Seeds of one observer built and run together by :func:`compare`."""


def plot_compare(rows: list[ObserverRow], path: str, dpi: int = 110) -> str:
    """|e(t)| and |qh' - q'| of every observer on log axes, into .png, .svg or .pdf.

    With several seeds each observer is drawn as its mean over the seeds with a band from the
    smallest to the largest seed. Zeros (the exact observer's velocity error) are not drawn and
    the legend says so (no artificial floor); the legend sits beside the axes, off the data.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 1, figsize=(11, 7), sharex=True, layout="constrained")
    seeds = max((r.band.count for r in rows), default=1)
    for k, row in enumerate(rows):
        if not row.band.count:
            continue
        color = f"C{k % 10}"
        r = row.result
        label = row.name
        if r is not None and not r.completed:
            label += f" (stopped at {r.stop_time:.3g} s)"
        for i, a in enumerate(ax):
            t, mean, lo, hi = row.band.of(i)
            shown = mean > 0
            lab = label if shown.any() else f"{label} (0 on this axis: not drawn)"
            a.plot(t, np.where(shown, mean, np.nan), lw=1, color=color, label=lab)
            if row.band.count > 1:
                a.fill_between(t, np.where(lo > 0, lo, np.nan), hi, color=color, alpha=0.2, lw=0)
    for a in ax:
        a.set_yscale("log")
    ax[0].set(ylabel="|e| [m]", title="task error")
    ax[1].set(ylabel="|qh' - q'| [rad/s]", xlabel="time [s]", title="velocity-estimation error")
    for a in ax:
        a.grid(True, which="both", alpha=0.3)
    handles, labels = ax[1].get_legend_handles_labels()
    note = f"mean over {seeds} seeds, band: min to max" if seeds > 1 else "one run each"
    fig.legend(handles, labels, loc="outside right upper", fontsize=8, title=note)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
