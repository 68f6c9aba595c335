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
from robotfb.errors import ConfigError
from robotfb.sim.build import build
from robotfb.sim.result import SimResult
from robotfb.sim.simulate import run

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


def observer_config(cfg: RunConfig, name: str) -> RunConfig:
    """``cfg`` with its observer replaced by ``name`` (options from ``[observers.NAME]``)."""
    data = cfg.model_dump(exclude_unset=True)
    if name == cfg.observer.name:
        opts = cfg.observer.options
    else:
        opts = {}
    opts = {**opts, **cfg.observers.get(name, {})}
    data["observer"] = {"name": name, **opts}
    return RunConfig.model_validate(data)


def compare(
    cfg: RunConfig,
    names: list[str],
    *,
    seeds: int = 1,
    source: str | None = None,
    progress: Callable[[str, int], None] | None = None,
) -> list[ObserverRow]:
    """Run the baseline and each observer in ``names`` (deduplicated, baseline first)."""
    order = [BASELINE] + [n for n in dict.fromkeys(names) if n != BASELINE]
    rows = []
    base_seed = cfg.sensing.seed
    for name in order:
        ocfg = observer_config(cfg, name)
        row: ObserverRow | None = None
        for i in range(seeds):
            data = ocfg.model_dump(exclude_unset=True)
            data.setdefault("sensing", {})["seed"] = base_seed + i
            try:
                setup = build(RunConfig.model_validate(data), source)
            except ConfigError as exc:  # e.g. an observer that refuses this sample period
                row = ObserverRow(name, {}, error=str(exc))
                break
            if row is None:
                row = ObserverRow(name, setup.observer.describe())
            res = run(setup)
            m = res.metrics()
            m["seed"] = base_seed + i
            row.runs.append(m)
            if row.result is None:
                row.result = res
            if progress is not None:
                progress(name, i)
        assert row is not None
        rows.append(row)
    return rows


def plot_compare(rows: list[ObserverRow], path: str, dpi: int = 110) -> str:
    """|e(t)| and |qh' - q'| of every observer, overlaid (log scale), into a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 1, figsize=(10, 7), sharex=True, layout="constrained")
    for row in rows:
        r = row.result
        if r is None or r.t.size == 0:
            continue
        e = np.linalg.norm(r.e, axis=1)
        ve = np.linalg.norm(r.dqh - r.dq, axis=1)
        label = row.name + ("" if r.completed else f" (stopped at {r.stop_time:.3g} s)")
        ax[0].semilogy(r.t, np.maximum(e, 1e-12), label=label, lw=1)
        ax[1].semilogy(r.t, np.maximum(ve, 1e-12), label=label, lw=1)
    ax[0].set(ylabel="|e| [m]", title="task error")
    ax[1].set(ylabel="|qh' - q'| [rad/s]", xlabel="time [s]", title="velocity-estimation error")
    for a in ax:
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=8)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
