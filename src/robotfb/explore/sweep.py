"""Parameter sweeps: every point of a ``--vary`` grid or sample, ``--seeds`` noise seeds each,
one row per run in a CSV or Parquet file, resumable, locally or on a Dask cluster.

Run ``i`` of a sweep is point ``i // seeds`` with ``[sensing] seed = base seed + i % seeds``;
the point list is a pure function of the flags (and ``--seed`` for random / sobol), so
``--resume`` regenerates it, checks that the file's rows belong to it, and runs only the ids the
file does not hold yet.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

from robotfb.errors import RobotfbError
from robotfb.explore import runner, spec
from robotfb.explore.store import Store

STATUS = ("completed", "stopped", "refused")


@dataclass
class Plan:
    """What a sweep runs: the base, the varied keys, the points and the seeds."""

    base: spec.Base
    varies: list[spec.Vary]
    points: list[tuple[Any, ...]]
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
        import hashlib
        import json

        text = json.dumps(
            [self.base.data, [v.text for v in self.varies], self.method, self.seeds,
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
    base = spec.Base.of(data, source)
    spec.validate(base, varies)
    pts = spec.points(varies, method, samples, seed)
    if len(pts) * seeds > spec.MAX_POINTS:
        raise RobotfbError(
            f"{len(pts)} points x --seeds {seeds} is more than {spec.MAX_POINTS:g} runs"
        )
    base_seed = int(base.data.get("sensing", {}).get("seed", 0))
    return Plan(base, varies, pts, seeds, base_seed, method)


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, int | float) and isinstance(b, int | float):
        return float(a) == float(b) or (math.isnan(float(a)) and math.isnan(float(b)))
    return str(a) == str(b)


def _check_rows(p: Plan, rows: list[dict[str, Any]], out: Path) -> None:
    for r in rows:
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


@dataclass
class Outcome:
    """The rows of a sweep's file after a call, and how the call ended."""

    rows: list[dict[str, Any]]
    new: int
    skipped: int
    finished: bool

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
    """
    store = Store(out, p.columns)
    if out.exists() and not resume:
        raise RobotfbError(f"--out {out} exists: --resume continues it, or choose another file")
    existing = store.read() if resume else []
    _check_rows(p, existing, out)
    have = {r["run"] for r in existing}
    todo = [i for i in range(p.total) if i not in have]
    rows = list(existing)
    done = 0

    def items() -> Iterator[runner.Item]:
        for i in todo:
            yield i, p.config(i)

    def on_rows(new: list[dict[str, Any]]) -> None:
        nonlocal done
        full = [{**p.values(r["run"]), **r} for r in new]
        store.write(full)
        rows.extend(full)
        done += len(new)
        if progress is not None:
            progress(done, len(todo))

    if progress is not None:
        progress(0, len(todo))
    store.open(existing)
    finished = True
    try:
        if todo:
            be = runner.backend(cluster, jobs)
            fixed = runner.task_size(len(todo), be.parallel) if cluster is not None else None
            finished = runner.execute(
                items(), be, on_rows, transient=transient, stop=stop, fixed_size=fixed
            )
    finally:
        store.close()
    return Outcome(rows, done, len(existing), finished)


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
