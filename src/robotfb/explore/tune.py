"""Gain tuning with Optuna: TPE over ``--vary KEY=LO:HI[:log]`` boxes (or value lists), one or
two objectives, the study kept in a storage (SQLite by default) so that later calls continue it.

* Objectives are run metrics to minimise; the aliases ``tracking`` (RMS |e| after the transient,
  ``rms_abs_e_rest``, m), ``peak-torque`` (``max_abs_tau``, N m) and ``torque-variation``
  (``tau_tv_per_s``, N m/s) name the usual ones. Two objectives make a multi-objective study
  (Pareto front).
* A run that a stop rule ends, or whose configuration is refused, or whose objective is not a
  finite number, is a *failed* trial (its status and message kept as trial attributes).
* ``require_check_gains``: each trial also runs ``check-gains``; a trial whose verdict is not
  "holds" (fails or unknown) is infeasible (Optuna's constraint ``check-gains`` = 1, else 0)
  and is never reported as the best.
* Trials are asked in batches (TPE with the constant liar for the pending ones) and run through
  the batch path on every core.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from robotfb.errors import RobotfbError
from robotfb.explore import runner, spec

ALIASES = {
    "tracking": "rms_abs_e_rest",
    "peak-torque": "max_abs_tau",
    "torque-variation": "tau_tv_per_s",
}
ATTR = "robotfb"


def objective_metric(name: str) -> str:
    """The metric an ``--objective`` names (an alias or a metric key).

    Raises
    ------
    RobotfbError
        For an unknown name.
    """
    metric = ALIASES.get(name, name)
    names = runner.metric_names()
    if metric not in names:
        raise RobotfbError(
            f"--objective {name!r} is not a metric; one of: {', '.join([*ALIASES, *names])}"
        )
    return metric


@dataclass
class Tuned:
    """A study after a call: the Optuna study, its objectives and the best trials."""

    study: Any
    metrics: list[str]
    base: spec.Base
    varies: list[spec.Vary]
    new: int

    def feasible(self) -> list[Any]:
        """Completed trials that satisfy the constraint (all, without one)."""
        from optuna.trial import TrialState

        done = self.study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
        return [t for t in done if all(c <= 0 for c in t.user_attrs.get("constraint", (0.0,)))]

    def best(self) -> list[Any]:
        """The best feasible trial (one objective) or the feasible Pareto front (two)."""
        ok = self.feasible()
        if not ok:
            return []
        if len(self.metrics) == 1:
            return [min(ok, key=lambda t: (t.values[0], t.number))]
        front = [
            t
            for t in ok
            if not any(
                all(a <= b for a, b in zip(u.values, t.values, strict=True))
                and u.values != t.values
                for u in ok
            )
        ]
        return sorted(front, key=lambda t: t.values[0])

    def values_of(self, trial: Any) -> list[Any]:
        """The trial's value of every varied key (in ``varies`` order)."""
        return [trial.params[v.key] for v in self.varies]

    def config_of(self, trial: Any) -> dict[str, Any]:
        """The configuration dict of a trial."""
        return spec.configure(self.base, self.varies, self.values_of(trial))


def _suggest(trial: Any, v: spec.Vary) -> Any:
    if v.values is not None:
        return trial.suggest_categorical(v.key, list(v.values))
    return trial.suggest_float(v.key, v.lo, v.hi, log=v.log)


def tune(
    data: dict[str, Any],
    vary: Sequence[str],
    *,
    trials: int,
    objectives: Sequence[str] = ("tracking",),
    storage: str = "sqlite:///study.db",
    study: str = "robotfb",
    seed: int = 0,
    transient: float = 10.0,
    require_check_gains: bool = False,
    check_samples: int = 500,
    check_effort: float | None = None,
    batch: int | None = None,
    source: str | None = None,
    stop: Callable[[], bool] = lambda: False,
    progress: Callable[[int, int], None] | None = None,
) -> Tuned:
    """Run ``trials`` more trials of the study (created on the first call).

    Parameters
    ----------
    data : dict
        The base configuration.
    vary : sequence of str
        ``KEY=LO:HI``, ``KEY=LO:HI:log`` or ``KEY=v1,v2,...``.
    trials : int
        Trials to add in this call.
    objectives : sequence of str
        One or two metric names or aliases (minimised).
    storage, study : str
        An Optuna storage URL and the study's name; a second call continues the study.
    seed : int
        Seed of the sampler (offset by the number of trials already in the study).
    transient : float
        End of the transient of ``rms_abs_e_rest``, s (must be below the duration).
    require_check_gains : bool
        Trials must pass check-gains (constraint).
    check_samples : int
        ``--samples`` of each trial's check-gains.
    check_effort : float, optional
        Each check's work budget where it has one (default: the check's own).
    batch : int, optional
        Trials run together (default: 2 per core).

    Raises
    ------
    RobotfbError
        For invalid flags, or a stored study made with other keys or objectives.
    """
    import os

    import optuna
    from optuna.trial import TrialState

    if trials < 1:
        raise RobotfbError(f"--trials must be >= 1 (got {trials})")
    if not transient > 0:
        raise RobotfbError(f"--transient must be > 0 s (got {transient:g})")
    if not 1 <= len(objectives) <= 2:
        raise RobotfbError("--objective: give one or two objectives")
    metrics = [objective_metric(o) for o in objectives]
    varies = [spec.parse_vary(v) for v in vary]
    if not varies:
        raise RobotfbError("--vary KEY=LO:HI[:log]: give at least one key to tune")
    for v in varies:
        if v.n is not None:
            raise RobotfbError(f"--vary {v.text}: tune takes LO:HI or LO:HI:log (no count)")
    base = spec.Base.of(data, source)
    spec.validate(base, varies)
    duration = base.data.get("simulation", {}).get("duration", 60.0)
    if "rms_abs_e_rest" in metrics and transient >= duration:
        raise RobotfbError(
            f"--transient {transient:g} s must be below the duration ({duration:g} s) for the "
            "tracking error after the transient"
        )
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    try:
        st = optuna.create_study(
            storage=storage,
            study_name=study,
            directions=["minimize"] * len(metrics),
            load_if_exists=True,
        )
    except (ValueError, ImportError, optuna.exceptions.OptunaError) as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise RobotfbError(f"--storage {storage} / --study {study}: {first}") from None
    except Exception as exc:  # e.g. sqlalchemy's errors for a bad URL or an unwritable file
        first = str(exc).splitlines()[0] if str(exc) else ""
        raise RobotfbError(f"--storage {storage}: {type(exc).__name__}: {first}") from None
    meta = {"objectives": metrics, "vary": [v.text for v in varies]}
    old = st.user_attrs.get(ATTR)
    if old is None:
        st.set_user_attr(ATTR, meta)
    elif old != meta:
        raise RobotfbError(
            f"--study {study} in {storage} was made with --objective {old['objectives']} and "
            f"--vary {old['vary']}; give the same ones to continue it, or another --study"
        )
    sampler = optuna.samplers.TPESampler(
        seed=seed + len(st.trials),
        multivariate=True,
        constant_liar=True,
    )
    st.sampler = sampler
    batch = batch or 2 * (os.cpu_count() or 1)
    done = 0
    if progress is not None:
        progress(0, trials)
    while done < trials and not stop():
        k = min(batch, trials - done)
        asked = [st.ask() for _ in range(k)]
        values = [[_suggest(t, v) for v in varies] for t in asked]
        configs = [spec.configure(base, varies, vals) for vals in values]
        rows, _ = runner.run_rows(list(enumerate(configs)), transient)
        for t, cfg, row in zip(asked, configs, rows, strict=True):
            if require_check_gains:
                c = _check(cfg, check_samples, check_effort)
                t.set_constraint("check-gains", c)  # the sampler's feasibility
                t.set_user_attr("constraint", (c,))  # ours, read back by Tuned.feasible
            t.set_user_attr("status", row["status"])
            if row["message"]:
                t.set_user_attr("message", row["message"])
            vals = [row[m] for m in metrics]
            if row["status"] != "completed" or not all(
                isinstance(x, int | float) and math.isfinite(x) for x in vals
            ):
                st.tell(t, state=TrialState.FAIL)
            else:
                st.tell(t, [float(x) for x in vals])
        done += k
        if progress is not None:
            progress(done, trials)
    return Tuned(st, metrics, base, varies, done)


def _check(cfg: dict[str, Any], samples: int, effort: float | None = None) -> float:
    """Constraint value of a trial: 0 when check-gains holds, 1 when it fails or cannot say."""
    from robotfb.config import parse_config
    from robotfb.errors import ConfigError
    from robotfb.explore.theorem import theorem
    from robotfb.sim.build import build

    try:
        th = theorem(build(parse_config(cfg)), samples=samples, effort=effort)
    except ConfigError:
        return 1.0
    return 0.0 if th.verdict is True else 1.0


def gains_toml(tuned: Tuned, trial: Any) -> str:
    """The trial's gains as a ``[gains]`` table to paste (plus the other varied settings)."""
    from robotfb.config import parse_config
    from robotfb.sim.build import build

    data = tuned.config_of(trial)
    setup = build(parse_config(data))
    g = setup.blocks.gains

    def val(x: Any) -> str:
        import numpy as np

        arr = np.atleast_1d(np.asarray(x, float))
        if arr.size > 1 and np.all(arr == arr[0]):
            arr = arr[:1]
        items = [f"{float(a):.6g}" for a in arr]
        return items[0] if len(items) == 1 else "[" + ", ".join(items) + "]"

    lines = ["[gains]", f"alpha = {val(g.alpha)}"]
    lines += [f"{k} = {val(getattr(g, k))}" for k in ("Ko1", "Ko3", "Kc")]
    if "Ko2" in data.get("gains", {}):
        lines.append(f"Ko2 = {val(g.Ko2)}")
    others: dict[str, list[str]] = {}
    for v in tuned.varies:
        if v.path[0] == "gains":
            continue
        sec, key = ".".join(v.path[:-1]), v.path[-1]
        cur = spec.get_key(data, v.path)
        shown = f'"{cur}"' if isinstance(cur, str) else val(cur)
        line = f"{key} = {shown}"
        if line not in others.setdefault(sec, []):
            others[sec].append(line)
    for sec, body in others.items():
        lines += ["", f"[{sec}]", *body]
    return "\n".join(lines)
