"""Compare velocity observers on one scenario: same robot, trajectory, gains and sensing.

The paper's ``model-free`` observer is the baseline row; each named observer is run on the same
configuration with only ``[observer]`` replaced (options from ``[observers.NAME]``). With
``seeds > 1`` each observer is run with the sensing seeds ``seed, seed + 1, ...`` and every
metric is reported as mean and standard deviation over the seeds.

:func:`compare` returns a :class:`Comparison`: a list of :class:`ObserverRow` with
:meth:`Comparison.to_pandas` (one row per observer) and short printed forms.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from robotfb.config import RunConfig
from robotfb.errors import ConfigError, RobotfbError
from robotfb.registry import PluginError
from robotfb.sim.batch import run_many
from robotfb.sim.build import build
from robotfb.sim.result import SimResult

BASELINE = "model-free"
#: the first controller of a comparison across controllers
PAPER = "paper"
KEYS = (
    "rms_abs_e_tail",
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
#: a pose task's |e| split into position (m) and orientation (rad): summarised when present
POSE_KEYS = (
    "final_abs_e_position",
    "final_abs_e_orientation",
    "rms_abs_e_tail_position",
    "rms_abs_e_tail_orientation",
)


class Band:
    """Mean, min and max over the seeds of a row's two plotted curves (the moving RMS of
    ``|e(t)|`` and of ``|qh'(t) - q'(t)|``, :func:`robotfb.plots.moving_rms`), accumulated
    seed by seed: its memory is that of one smoothed curve (about 200 points), whatever the
    number of seeds. Seeds of different lengths (a stopped run) share the shortest grid."""

    def __init__(self) -> None:
        self.count = 0
        self.t: np.ndarray | None = None
        self._sum: list[np.ndarray] = []
        self._lo: list[np.ndarray] = []
        self._hi: list[np.ndarray] = []

    def add(self, t: np.ndarray, *ys: np.ndarray) -> None:
        """Add one seed: times ``t`` (s) and the raw curves ``ys`` (m and rad/s)."""
        from robotfb.plots import moving_rms

        smooth = [moving_rms(t, y) for y in ys]
        tt = np.array(smooth[0][0], dtype=float)
        vals = [np.array(y, dtype=float) for _, y in smooth]
        if self.count == 0:
            self.t, self._sum = tt, vals
            self._lo, self._hi = [v.copy() for v in vals], [v.copy() for v in vals]
        else:
            m = min(self.t.size, tt.size)  # type: ignore[union-attr]
            self.t = self.t[:m]  # type: ignore[index]
            for i, v in enumerate(vals):
                self._sum[i] = self._sum[i][:m] + v[:m]
                self._lo[i] = np.minimum(self._lo[i][:m], v[:m])
                self._hi[i] = np.maximum(self._hi[i][:m], v[:m])
        self.count += 1

    def curve(self, i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(t, mean, min, max)`` of curve ``i`` (0: ``|e|``, 1: ``|qh' - q'|``) over the
        seeds."""
        return self.t, self._sum[i] / self.count, self._lo[i], self._hi[i]  # type: ignore[return-value]

    def __len__(self) -> int:
        return self.count


@dataclass
class ObserverRow:
    """Results of one observer over the seeds."""

    name: str
    settings: dict[str, Any]
    runs: list[dict[str, Any]] = field(default_factory=list)
    result: SimResult | None = None  # the first seed's run, for plots
    #: the smoothed |e(t)| and |qh'(t) - q'(t)| over the seeds, for the mean +- band of the plot
    band: Band = field(default_factory=Band)
    error: str | None = None  # the observer could not be built for this scenario
    #: the controller of the row when compare runs several (None: the scenario's, one axis)
    controller: str | None = None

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
        if self.controller is not None:
            out["controller"] = self.controller
        pose = any("final_abs_e_position" in r for r in self.runs)
        for k in KEYS + (POSE_KEYS if pose else ()):
            vals = np.array([r.get(k, np.nan) for r in self.runs], dtype=float)
            finite = vals[np.isfinite(vals)]
            out[k] = float(finite.mean()) if finite.size else float("nan")
            out[k + "_std"] = float(finite.std()) if finite.size > 1 else 0.0
        windows = [r["tail_window"] for r in self.runs if "tail_window" in r]
        out["tail_window"] = float(np.mean(windows)) if windows else float("nan")
        out["diverged"] = self.diverged
        out["error"] = self.error
        return out

    def __repr__(self) -> str:
        if self.error:
            return f"ObserverRow({self.name}: not run: {self.error})"
        tail = self.summary()["rms_abs_e_tail"] if self.runs else float("nan")
        stopped = f", {len(self.diverged)} stopped" if self.diverged else ""
        return (
            f"ObserverRow({self.name}: {len(self.runs)} runs{stopped}, RMS |e| tail {tail:.3g} m)"
        )


class Comparison(list):
    """The rows of :func:`compare` (a list of :class:`ObserverRow`, baseline first)."""

    @property
    def rows(self) -> list[ObserverRow]:
        """The rows as a plain list."""
        return list(self)

    def summaries(self) -> list[dict[str, Any]]:
        """:meth:`ObserverRow.summary` of every row."""
        return [r.summary() for r in self]

    def to_pandas(self) -> Any:
        """One row per observer (index ``observer``): ``seeds``, every metric of :data:`KEYS`
        (mean over the seeds) with its ``*_std``, ``tail_window`` (s), ``stopped`` (runs a stop
        rule ended) and ``error`` (why an observer was not run, else None)."""
        import pandas as pd

        recs = []
        for s in self.summaries():
            s = dict(s)
            s["stopped"] = len(s.pop("diverged"))
            recs.append(s)
        return pd.DataFrame(recs).set_index("observer")

    def __repr__(self) -> str:
        return "Comparison([" + ", ".join(repr(r) for r in self) + "])"


def observer_config(cfg: RunConfig, name: str) -> RunConfig:
    """``cfg`` with its observer replaced by ``name`` (options from ``[observers.NAME]``)."""
    data = cfg.model_dump(exclude_unset=True)
    own = cfg.observer.options if name == cfg.observer.name else {}
    data["observer"] = {"name": name, **own, **cfg.observers.get(name, {})}
    return RunConfig.model_validate(data)


def controller_config(cfg: RunConfig, name: str) -> RunConfig:
    """``cfg`` with its controller replaced by ``name`` (options from ``[controllers.NAME]``)."""
    data = cfg.model_dump(exclude_unset=True)
    own = cfg.controller.options if name == cfg.controller.name else {}
    data["controller"] = {"name": name, **own, **cfg.controllers.get(name, {})}
    return RunConfig.model_validate(data)


def pairs(
    cfg: RunConfig, names: list[str], controllers: list[str] | None
) -> list[tuple[str | None, str]]:
    """The rows' (controller, observer) pairs: without ``controllers`` the baseline observer
    and each of ``names`` (deduplicated, baseline first) under the scenario's controller; with
    them, every controller (the paper's first) times those observers (the scenario's observer
    alone when ``names`` is empty)."""
    if controllers is None:
        obs = [BASELINE] + [n for n in dict.fromkeys(names) if n != BASELINE]
        return [(None, o) for o in obs]
    obs = (
        [BASELINE] + [n for n in dict.fromkeys(names) if n != BASELINE]
        if names
        else [cfg.observer.name]
    )
    ctl = [PAPER] + [c for c in dict.fromkeys(controllers) if c != PAPER]
    return [(c, o) for c in ctl for o in obs]


def compare(
    cfg: RunConfig,
    names: list[str],
    *,
    seeds: int = 1,
    source: str | None = None,
    progress: Callable[[str, int], None] | None = None,
    controllers: list[str] | None = None,
    stop: Callable[[], bool] = lambda: False,
) -> Comparison:
    """Run the baseline and each observer in ``names`` (deduplicated, baseline first); with
    ``controllers``, every controller (the paper's first) with each (:func:`pairs`).

    The seeds of a row are built and run :data:`GROUP` at a time. A plugin's failure
    (:func:`robotfb.registry.blame`) or any error a run raises ends its row with the error,
    not the comparison. ``stop`` is polled between groups and by the runs of a group between
    their chunks (:func:`robotfb.sim.batch.run_many`): True (Ctrl-C) returns the rows so far,
    the last one with the seeds it finished (a seed cut short is left out).
    """
    rows = Comparison()
    base_seed = cfg.sensing.seed
    if base_seed + seeds - 1 > 2**63 - 1:  # the last seeds beyond TOML's integers
        from robotfb.origins import where

        raise ConfigError(
            f"{where(source, ('sensing', 'seed'), flag_colon=False)} {base_seed} with --seeds "
            f"{seeds} reaches seed {base_seed + seeds - 1}, beyond the 64-bit range of seeds"
        )
    todo = list(pairs(cfg, names, controllers))
    # several observers: one bound driver per controller shared by all (same bits, cheaper
    # to compile: robotfb.sim.batch.shared_driver)
    bind = len({name for _, name in todo}) > 1
    for ctl, name in todo:
        if stop():
            break
        ocfg = observer_config(cfg if ctl is None else controller_config(cfg, ctl), name)
        row: ObserverRow | None = None
        failed = None
        for k in range(0, seeds, GROUP):
            if stop():
                break
            try:
                setups = []
                for i in range(k, min(k + GROUP, seeds)):
                    data = ocfg.model_dump(exclude_unset=True)
                    data.setdefault("sensing", {})["seed"] = base_seed + i
                    setups.append(build(RunConfig.model_validate(data), source))
            except (ConfigError, PluginError) as exc:  # e.g. refusing this sample period
                failed = str(exc)
                break
            if row is None:
                row = ObserverRow(name, setups[0].blocks.observer.describe(), controller=ctl)
            try:
                results = run_many(setups, bind=bind, stop=stop)
            except Exception as exc:  # a run raised: this row's error (a plugin's: named)
                from robotfb.registry import attribute_loaded

                named = attribute_loaded(exc, "during the run")
                failed = str(named) if named else f"failed: {type(exc).__name__}: {exc}"
                break
            del setups
            for i, res in enumerate(results, start=k):
                if isinstance(res, PluginError):  # a plugin's failure is its row
                    failed = str(res)
                    break
                if isinstance(res, RobotfbError):
                    raise res
                if (res.stop_cause or "").startswith("interrupted at t = "):
                    continue  # a seed cut short by Ctrl-C is not one of the row's runs
                m = res.metrics()
                m["seed"] = base_seed + i
                row.runs.append(m)
                if row.result is None:
                    row.result = res
                row.band.add(
                    res.t, np.linalg.norm(res.e, axis=1), np.linalg.norm(res.dqh - res.dq, axis=1)
                )
                del res
                if progress is not None:
                    progress(name, i)
            del results
            if failed is not None:
                break
        if failed is not None:
            rows.append(
                ObserverRow(name, row.settings if row else {}, error=failed, controller=ctl)
            )
        elif row is not None and row.runs:  # (no seed finished before a Ctrl-C: not shown)
            rows.append(row)
    return rows


GROUP = 8
"""Seeds of one observer built and run together by :func:`compare`."""


def plot_compare(rows: list[ObserverRow], path: str, dpi: int = 110) -> str:
    """|e(t)| and |qh' - q'| of every observer on log axes, into .png, .svg or .pdf
    (:func:`robotfb.plots.figure_compare`)."""
    from robotfb.plots import figure_compare, save

    return str(save(figure_compare(rows), path, dpi))
