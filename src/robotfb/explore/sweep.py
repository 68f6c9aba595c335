"""Parameter sweeps: every point of a ``--vary`` grid or sample, ``--seeds`` noise seeds each,
one row per run in a CSV or Parquet file, resumable, locally or on a Dask cluster.

Run ``i`` of a sweep is point ``i // seeds`` with ``[sensing] seed = base seed + i % seeds``;
the point list is a pure function of the flags (and ``--seed`` for random / sobol), so
``--resume`` regenerates it, checks that the file's rows belong to it, and runs only the ids the
file does not hold yet. What else makes the rows (the resolved base configuration with the
contents of the files it reads, the metric window ``--transient``, the robotfb version) is the
sweep's identity (:mod:`robotfb.explore.identity`), recorded next to the rows
(``FILE.sweep.json``) and compared by ``--resume``: a file made by anything else is refused,
naming what differs.

Memory does not grow with the sweep: the points are made from their index, rows go to the file
as their task finishes and only a summary (counts per status, the best rows by one metric, the
first rows that did not complete) is kept.
"""

from __future__ import annotations

import hashlib
import heapq
import json
import math
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

from robotfb.errors import RobotfbError
from robotfb.explore import runner, spec
from robotfb.explore.identity import check_identity, digested, identity
from robotfb.explore.store import Store

STATUS = ("completed", "stopped", "refused", "failed")


@dataclass
class Plan:
    """What a sweep runs: the base, the varied keys, the points and the seeds."""

    base: spec.Base
    varies: list[spec.Vary]
    points: Sequence[tuple[Any, ...]]
    seeds: int
    base_seed: int
    method: str
    metrics: list[str] = field(default_factory=runner.metric_names)

    @property
    def total(self) -> int:
        """Number of runs."""
        return len(self.points) * self.seeds

    @property
    def columns(self) -> list[str]:
        """The output file's columns."""
        keys = [v.key for v in self.varies]
        cols = ["run", "sweep", *keys, "sensing.seed", "status", "stop_time", "message"]
        return cols + self.metrics

    @cached_property
    def fingerprint(self) -> str:
        """A short hash of the base configuration and the flags that make the points: rows
        of another base (another --duration, file, robot...) are refused by --resume."""

        text = json.dumps(
            [digested(self.base.data), [v.text for v in self.varies], self.method, self.seeds,
             self.base_seed, [list(map(str, p)) for p in self.points[:1]], len(self.points)],
            sort_keys=True, default=str,
        )  # fmt: skip
        return "s-" + hashlib.sha256(text.encode()).hexdigest()[:12]

    def values(self, run_id: int) -> dict[str, Any]:
        """The varied values and the seed of a run."""
        point = self.points[run_id // self.seeds]
        out = {"sweep": self.fingerprint}
        out.update({v.key: x for v, x in zip(self.varies, point, strict=True)})
        out["sensing.seed"] = self.base_seed + run_id % self.seeds
        return out

    def config(self, run_id: int) -> dict[str, Any]:
        """The configuration dict of a run."""
        data = spec.configure(self.base, self.varies, self.points[run_id // self.seeds])
        if self.seeds > 1:
            data.setdefault("sensing", {})["seed"] = self.base_seed + run_id % self.seeds
        return data


def plan(
    data: dict[str, Any],
    vary: Sequence[str],
    *,
    method: str = "grid",
    samples: int | None = None,
    seed: int = 0,
    seeds: int = 1,
    source: str | None = None,
) -> Plan:
    """Parse and validate the flags into a :class:`Plan`.

    Parameters
    ----------
    data : dict
        The base configuration (a TOML file's contents with command-line options on top).
    vary : sequence of str
        The ``--vary KEY=SPEC`` values.
    method, samples, seed : str, int, int
        ``grid`` (the product) or ``random`` / ``sobol`` with ``samples`` points drawn with
        ``seed``.
    seeds : int
        Noise seeds per point.

    Raises
    ------
    RobotfbError
        For invalid flags or values (the message names the flag).
    """
    if not 1 <= seeds <= 100_000:
        raise RobotfbError(f"--seeds must be in 1..100000 (got {seeds})")
    varies = [spec.parse_vary(v) for v in vary]
    if seeds > 1 and any(v.path == ("sensing", "seed") for v in varies):
        raise RobotfbError("--seeds cannot be used with --vary sensing.seed")
    pts = spec.lazy_points(varies, method, samples, seed)
    if len(pts) * seeds > spec.MAX_POINTS:
        raise RobotfbError(
            f"{len(pts):,} points x --seeds {seeds} is {len(pts) * seeds:,} runs, more than the "
            f"limit of {spec.MAX_POINTS:,}"
        )
    base = spec.Base.of(data, source)
    spec.validate(base, varies, source)
    base_seed = int(base.data.get("sensing", {}).get("seed", 0))
    last = base_seed + seeds - 1
    if last > 2**63 - 1:  # a seed of the last runs beyond TOML's integers: refused row by row
        from robotfb.origins import where

        raise RobotfbError(
            f"{where(source, ('sensing', 'seed'), flag_colon=False)} {base_seed} with --seeds "
            f"{seeds} reaches seed {last}, beyond the 64-bit range of seeds (at most "
            f"{2**63 - 1 - (seeds - 1)} with --seeds {seeds})"
        )
    return Plan(base, varies, pts, seeds, base_seed, method)


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, int | float) and isinstance(b, int | float):
        return float(a) == float(b) or (math.isnan(float(a)) and math.isnan(float(b)))
    return str(a) == str(b)


def _check_row(p: Plan, r: dict[str, Any], out: Path) -> None:
    rid = r.get("run")
    if not isinstance(rid, int) or not 0 <= rid < p.total:
        raise RobotfbError(f"--out {out}: run {rid!r} is not a run of this sweep")
    if r.get("sweep") != p.fingerprint:
        raise RobotfbError(
            f"--out {out}: its rows come from a sweep with another base configuration or "
            "other flags (--config, --robot, --duration, --method, --samples, --seed, "
            "--seeds, --vary); use another --out file"
        )
    for k, v in p.values(rid).items():
        if not _same(r.get(k), v):
            raise RobotfbError(
                f"--out {out}: run {rid} has {k} = {r.get(k)!r}, this sweep's is {v!r} "
                "(written by another sweep?); use another --out file"
            )


def _check_rows(p: Plan, rows: Iterable[dict[str, Any]], out: Path) -> None:
    for r in rows:
        _check_row(p, r, out)


class Tally:
    """What a sweep's summary needs, kept as rows stream by: the number of distinct runs,
    counts per status, the ``top`` best completed rows by ``metric`` and the ``others`` rows
    of smallest run id that did not complete."""

    def __init__(self, metric: str = "rms_abs_e_tail", top: int = 5, others: int = 3) -> None:
        self.metric, self.top, self.others = metric, top, others
        self.n = 0
        self.counts = dict.fromkeys(STATUS, 0)
        self._best: list[tuple[float, int, int, dict[str, Any]]] = []
        self.not_completed: list[dict[str, Any]] = []
        self._k = 0

    def add(self, r: dict[str, Any]) -> None:
        """Count one row."""
        self.n += 1
        st = r.get("status")
        if st in self.counts:
            self.counts[st] += 1
        if st != "completed":  # keep the smallest run ids (the same however runs finished)
            self.not_completed.append(r)
            self.not_completed.sort(key=lambda x: x["run"])
            del self.not_completed[self.others :]
            return
        v = r.get(self.metric)
        if not (isinstance(v, int | float) and math.isfinite(v)):
            return
        self._k += 1
        item = (-float(v), -int(r["run"]), self._k, r)  # a max-heap of the k smallest
        if len(self._best) < self.top:
            heapq.heappush(self._best, item)
        elif item > self._best[0]:
            heapq.heapreplace(self._best, item)

    @property
    def best(self) -> list[dict[str, Any]]:
        """The best rows, best first (ties: the smaller run id)."""
        return [t[3] for t in sorted(self._best, key=lambda t: (-t[0], -t[1]))]


class Outcome:
    """How a sweep call ended: the summary of the file's rows (:class:`Tally`) and counts.

    ``rows`` (read again from the file when the outcome was made from a tally) is for plots,
    tests and :meth:`to_pandas`; the summary itself never holds every row.
    """

    def __init__(
        self, rows: Tally | Sequence[dict[str, Any]], new: int, skipped: int, finished: bool,
        out: Path | None = None, columns: Sequence[str] = (),
    ) -> None:  # fmt: skip
        if isinstance(rows, Tally):
            self.tally, self._rows = rows, None
        else:
            self.tally, self._rows = Tally(), list(rows)
            for r in self._rows:
                self.tally.add(r)
        self.new, self.skipped, self.finished = new, skipped, finished
        self.out, self.columns = out, list(columns)

    @property
    def rows(self) -> list[dict[str, Any]]:
        """Every row of the file (read again from it)."""
        if self._rows is not None:
            return self._rows
        if self.out is None:
            return []
        return list(_distinct(Store(self.out, self.columns).rows()))

    def to_pandas(self) -> Any:
        """The rows as a pandas DataFrame indexed by run id (one column per key and metric, as
        in the ``--out`` file)."""
        import pandas as pd

        return pd.DataFrame(self.rows).set_index("run")

    def __repr__(self) -> str:
        how = "finished" if self.finished else "interrupted"
        parts = ", ".join(f"{v} {k}" for k, v in self.tally.counts.items())
        return f"Outcome({self.tally.n} rows: {parts}; {self.new} new, {how})"


def _distinct(rows: Iterable[dict[str, Any]]) -> Iterator[dict[str, Any]]:
    """Each run's first row (a file written by two old writers at once may repeat runs)."""
    seen: set[int] = set()
    for r in rows:
        rid = r.get("run")
        if isinstance(rid, int):
            if rid in seen:
                continue
            seen.add(rid)
        yield r

    def to_pandas(self) -> Any:
        """The rows as a pandas DataFrame indexed by run id (one column per key and metric, as
        in the ``--out`` file)."""
        import pandas as pd

        return pd.DataFrame(self.rows).set_index("run")

    def __repr__(self) -> str:
        c = counts(self.rows)
        how = "finished" if self.finished else "interrupted"
        parts = ", ".join(f"{v} {k}" for k, v in c.items())
        return f"Outcome({len(self.rows)} rows: {parts}; {self.new} new, {how})"


def run(
    p: Plan,
    out: Path,
    *,
    resume: bool = False,
    cluster: str | Any | None = None,
    jobs: int | None = None,
    transient: float = 10.0,
    stop: Callable[[], bool] = lambda: False,
    progress: Callable[[int, int], None] | None = None,
    metric: str = "rms_abs_e_tail",
    top: int = 5,
) -> Outcome:
    """Run the plan's runs that ``out`` does not hold yet, appending their rows.

    Parameters
    ----------
    p : Plan
        The sweep.
    out : Path
        ``.csv`` or ``.parquet`` file (see :mod:`robotfb.explore.store`).
    resume : bool
        Continue an existing file (without it an existing file is an error).
    cluster : str or distributed.Client, optional
        ``"local"`` (a LocalCluster), a scheduler address, or a Client; None: local processes.
    jobs : int, optional
        Local worker processes (1: this process; default every core), or LocalCluster workers.
    transient : float
        End of the transient for the ``*_transient`` / ``*_rest`` metrics, s.
    stop : callable
        Polled while running; True stops (Ctrl-C): finished rows are kept.
    progress : callable, optional
        ``progress(done, total)`` after every finished task (counts of this call's runs).
    metric, top : str, int
        The summary's ranking (:class:`Tally`).

    Raises
    ------
    RobotfbError
        For a file of another sweep, a file another process writes, or a file that cannot be
        written.
    """
    import numpy as np

    out = Path(out)
    store = Store(out, p.columns)
    store.lock()
    try:
        return _run_locked(p, store, resume, cluster, jobs, transient, stop, progress,
                           Tally(metric, top), np.zeros(p.total, dtype=bool))  # fmt: skip
    finally:
        store.unlock()


def _run_locked(
    p: Plan, store: Store, resume: bool, cluster: Any, jobs: int | None, transient: float,
    stop: Callable[[], bool], progress: Callable[[int, int], None] | None, tally: Tally,
    have: Any,
) -> Outcome:  # fmt: skip
    out = store.path
    if out.exists() and not resume:
        raise RobotfbError(f"--out {out} exists: --resume continues it, or choose another file")
    ident = identity(p, transient)
    old = store.read_identity() if resume and out.exists() else None
    skipped = 0
    if resume and out.exists():
        any_rows = False
        for r in _distinct(store.rows()):
            any_rows = True
            if skipped == 0:  # the first row: the record must say who made them
                check_identity(old, ident, out, True)
            _check_row(p, r, out)
            have[r["run"]] = True
            skipped += 1
            tally.add(r)
        if not any_rows:
            check_identity(old, ident, out, False)
    store.digest = store.file_digest()
    n_todo = p.total - skipped
    done = 0

    def items() -> Iterator[runner.Item]:
        for i in range(p.total):
            if not have[i]:
                yield i, p.config(i)

    def on_rows(new: list[dict[str, Any]]) -> None:
        nonlocal done
        full = [{**p.values(r["run"]), **r} for r in new if not have[r["run"]]]
        store.write(full)
        for r in full:
            have[r["run"]] = True
            tally.add(r)
        done += len(full)
        if progress is not None:
            progress(done, n_todo)

    if progress is not None:
        progress(0, n_todo)
    store.open(skipped > 0)
    store.write_identity(ident)
    finished = True
    try:
        if n_todo:
            be = runner.backend(cluster, jobs)
            fixed = runner.task_size(n_todo, be.parallel) if cluster is not None else None
            finished = runner.execute(
                items(), be, on_rows, transient=transient, stop=stop, fixed_size=fixed
            )
    finally:
        store.close()
    return Outcome(tally, done, skipped, finished, out, p.columns)


# ----------------------------------------------------------------------------------------------
# summary


def counts(rows: Sequence[dict[str, Any]]) -> dict[str, int]:
    """Number of rows per status."""
    return {s: sum(r.get("status") == s for r in rows) for s in STATUS}


def best(rows: Sequence[dict[str, Any]], metric: str, k: int = 5) -> list[dict[str, Any]]:
    """The ``k`` completed runs with the smallest ``metric`` (NaN values skipped)."""
    ok = [
        r
        for r in rows
        if r.get("status") == "completed"
        and isinstance(r.get(metric), int | float)
        and math.isfinite(r[metric])
    ]
    return sorted(ok, key=lambda r: (r[metric], r["run"]))[:k]
