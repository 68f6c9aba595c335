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
  the batch path on every core. Ctrl-C stops between runs and checks: the trials told so far
  are kept, the asked ones not yet told are failed trials marked ``interrupted``.
* A study records what made its values (:func:`study_identity`: objectives, keys, the resolved
  base configuration with the files it reads, ``--transient``, the check-gains constraint and
  the robotfb version) and a later call continues it only when all of them are the same; a
  study not made by ``robotfb tune`` is refused. Creating a SQLite study takes a lock on
  ``FILE.lock`` (two calls creating one study at once both succeed, one after the other).
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from robotfb.errors import RobotfbError, cut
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

    def config_of(self, trial: Any) -> dict[str, Any]:
        """The configuration dict of a trial (its value of every varied key)."""
        return spec.configure(self.base, self.varies, [trial.params[v.key] for v in self.varies])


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

    from robotfb.explore.theorem import check_effort as _effort
    from robotfb.explore.theorem import check_samples as _samples

    if not 1 <= trials <= MAX_TRIALS:
        raise RobotfbError(f"--trials must be in 1..{MAX_TRIALS} (got {trials})")
    spec.check_seed(seed, "--sampler-seed")
    if require_check_gains:
        _samples(check_samples, "--check-samples")
    _effort(check_effort, "--check-effort")
    if not transient > 0:
        raise RobotfbError(f"--transient must be > 0 s (got {transient:g})")
    if not 1 <= len(objectives) <= 2:
        raise RobotfbError("--objective: give one or two objectives")
    metrics = [objective_metric(o) for o in objectives]
    if len(set(metrics)) < len(metrics):  # a Pareto front of one metric against itself
        raise RobotfbError(
            f"--objective {' and '.join(objectives)}: the same metric ({metrics[0]}) twice; "
            "give two different objectives or one"
        )
    check_study_name(study)
    varies = [spec.parse_vary(v) for v in vary]
    if not varies:
        raise RobotfbError("--vary KEY=LO:HI[:log]: give at least one key to tune")
    for v in varies:
        if v.n is not None:
            raise RobotfbError(f"--vary {v.text}: tune takes LO:HI or LO:HI:log (no count)")
    base = spec.Base.of(data, source)
    spec.validate(base, varies, source)
    duration = base.data.get("simulation", {}).get("duration", 60.0)
    if "rms_abs_e_rest" in metrics and transient >= duration:
        raise RobotfbError(
            f"--transient {transient:g} s must be below the duration ({duration:g} s) for the "
            "tracking error after the transient"
        )
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    meta = study_identity(base, metrics, varies, transient, require_check_gains,
                          check_samples, check_effort)  # fmt: skip
    with _storage_lock(storage):
        st = _open_study(storage, study, len(metrics))
        _check_study(st, meta, storage, study)
    st.sampler = optuna.samplers.TPESampler(
        seed=(seed + len(st.trials)) % (spec.MAX_SEED + 1), multivariate=True, constant_liar=True
    )
    batch = batch or 2 * (os.cpu_count() or 1)
    hard = getattr(stop, "hard", contextlib.nullcontext)
    done = 0
    if progress is not None:
        progress(0, trials)
    while done < trials and not stop():
        k = min(batch, trials - done)
        asked = [st.ask() for _ in range(k)]
        values = [[_suggest(t, v) for v in varies] for t in asked]
        configs = [spec.configure(base, varies, vals) for vals in values]
        rows, _ = runner.run_rows(list(enumerate(configs)), transient)
        told = 0
        for t, cfg, row in zip(asked, configs, rows, strict=True):
            if require_check_gains:
                try:
                    if stop():
                        raise KeyboardInterrupt
                    with hard():
                        c = _check(cfg, check_samples, check_effort)
                except KeyboardInterrupt:  # the trials told are kept, the rest interrupted
                    for u in asked[told:]:
                        u.set_user_attr("status", "interrupted")
                        st.tell(u, state=TrialState.FAIL)
                    break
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
            told += 1
        done += told
        if progress is not None:
            progress(done, trials)
    return Tuned(st, metrics, base, varies, done)


MAX_TRIALS = 1_000_000
"""Most ``--trials`` of one call."""


def study_identity(
    base: spec.Base, metrics: Sequence[str], varies: Sequence[spec.Vary], transient: float,
    require_check_gains: bool, check_samples: int, check_effort: float | None,
) -> dict[str, Any]:  # fmt: skip
    """What makes a study's values: a later call continues the study only with the same."""
    import hashlib
    import json

    from robotfb import __version__
    from robotfb.explore.identity import file_digests

    resolved = base.setup.config.model_dump(mode="json")
    files: dict[str, str] = {}
    file_digests(resolved, files)
    text = json.dumps([resolved, base.data, files], sort_keys=True, default=str)
    return {
        "objectives": list(metrics),
        "vary": [v.text for v in varies],
        "config": hashlib.sha256(text.encode()).hexdigest()[:16],
        "duration": float(base.setup.config.simulation.duration),
        "transient": float(transient),
        "check_gains": [
            bool(require_check_gains),
            int(check_samples) if require_check_gains else None,
            check_effort if require_check_gains else None,
        ],
        "robotfb": __version__,
    }


_FLAGS = {
    "objectives": "--objective",
    "vary": "--vary",
    "duration": "--duration",
    "transient": "--transient",
    "check_gains": "--require-check-gains / --check-samples / --check-effort",
    "robotfb": "robotfb version",
    "config": "base configuration (the configuration file, --set, an option, or a file it "
    "reads such as a URDF)",
}


def _check_study(st: Any, meta: dict[str, Any], storage: str, study: str) -> None:
    """Record ``meta`` in a new study; refuse a foreign study or one made otherwise."""
    from optuna.study import StudyDirection

    where = f"--study {study} in {storage}"
    old = st.user_attrs.get(ATTR)
    if old is None:
        if st.trials:
            raise RobotfbError(
                f"{where} was not made by robotfb tune ({len(st.trials)} trials and no robotfb "
                "record); give another --study"
            )
        if any(d != StudyDirection.MINIMIZE for d in st.directions):
            raise RobotfbError(f"{where} maximises; robotfb tune minimises: give another --study")
        st.set_user_attr(ATTR, meta)
        return
    if not isinstance(old, dict):
        raise RobotfbError(f"{where} has a robotfb record that is not tune's; give another --study")
    for key, flag in _FLAGS.items():
        if old.get(key) != meta[key]:
            shown = "" if key == "config" else f": {old.get(key)!r}, this call's {meta[key]!r}"
            raise RobotfbError(
                f"{where} was made with another {flag}{shown}; give the same ones to continue "
                "it, or another --study"
            )


#: the longest ``--study`` name (Optuna's column for it is 512 characters)
MAX_STUDY_NAME = 512


def check_study_name(study: str) -> None:
    """Refuse a ``--study`` name that is empty, not printable or too long.

    Raises
    ------
    RobotfbError
        ``"--study ...: why"``.
    """
    if not isinstance(study, str) or not study.strip():
        raise RobotfbError("--study must be a name (got an empty one)")
    if not study.isprintable():
        raise RobotfbError(f"--study {cut(repr(study))}: only printable characters")
    if len(study) > MAX_STUDY_NAME:
        raise RobotfbError(
            f"--study {cut(study)}: at most {MAX_STUDY_NAME} characters (got {len(study)})"
        )


def check_foreign_sqlite(storage: str) -> None:
    """Refuse a ``sqlite:///FILE`` storage that is another program's database: a SQLite file
    with tables but none of Optuna's (tune would add its tables to it).

    Raises
    ------
    RobotfbError
        ``"--storage URL: ..."``.
    """
    import sqlite3
    from pathlib import Path

    if not storage.startswith("sqlite:///"):
        return
    path = Path(storage[len("sqlite:///") :])
    if not path.is_file() or path.stat().st_size == 0:
        return  # a new storage, or one sqlalchemy names the problem of
    try:
        con = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
        try:
            rows = con.execute("SELECT name FROM sqlite_master WHERE type='table'")
            tables = {r[0] for r in rows}
        finally:
            con.close()
    except sqlite3.Error:
        return  # not a database: the open names it
    if tables and "studies" not in tables:
        shown = ", ".join(sorted(tables)[:5]) + (", ..." if len(tables) > 5 else "")
        raise RobotfbError(
            f"--storage {storage}: a SQLite database of another program (tables: {cut(shown)}), "
            "not an Optuna storage; give another file"
        )


def _open_study(storage: str, study: str, n: int) -> Any:
    import optuna

    check_foreign_sqlite(storage)
    last: Exception | None = None
    for _ in range(3):  # another call may be creating the same storage or study right now
        try:
            return optuna.create_study(
                storage=storage, study_name=study, directions=["minimize"] * n,
                load_if_exists=True,
            )  # fmt: skip
        except (ValueError, ImportError, optuna.exceptions.OptunaError) as exc:
            if "already exists" in str(exc) and not isinstance(exc, ValueError):
                last = exc
                continue
            first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise RobotfbError(f"--storage {storage} / --study {study}: {first}") from None
        except Exception as exc:  # e.g. sqlalchemy's errors for a bad URL or an unwritable file
            if "already exists" in str(exc):
                last = exc
                continue
            first = str(exc).splitlines()[0] if str(exc) else ""
            raise RobotfbError(f"--storage {storage}: {type(exc).__name__}: {first}") from None
    first = str(last).splitlines()[0] if last is not None and str(last) else ""
    raise RobotfbError(f"--storage {storage}: {first}")


class _storage_lock:
    """An exclusive lock on ``FILE.lock`` next to a SQLite storage while a study is opened or
    created (waits up to 60 s for another call; other storages: no lock)."""

    def __init__(self, storage: str) -> None:
        self.path = None
        if storage.startswith("sqlite:///") and storage[len("sqlite:///") :] not in (
            "",
            ":memory:",
        ):
            self.path = storage[len("sqlite:///") :] + ".lock"
        self.fd: int | None = None

    def __enter__(self) -> None:
        import os
        import time

        try:
            import fcntl
        except ImportError:  # pragma: no cover
            return
        if self.path is None:
            return
        try:
            self.fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError:
            return  # an unwritable place: optuna says so with the storage's own error
        deadline = time.monotonic() + 60.0
        while True:
            try:
                fcntl.flock(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                return
            except OSError:
                if time.monotonic() > deadline:
                    os.close(self.fd)
                    self.fd = None
                    raise RobotfbError(
                        f"--storage: {self.path} is held by another robotfb tune for over 60 s"
                    ) from None
                time.sleep(0.05)

    def __exit__(self, *exc: Any) -> None:
        import os

        if self.fd is not None:
            os.close(self.fd)
            self.fd = None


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
