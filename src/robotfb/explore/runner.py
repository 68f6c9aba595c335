"""Running many configurations in tasks: in this process, on local worker processes, or on a
Dask distributed cluster, with one task function (:func:`run_rows`) everywhere.

A task is a list of ``(run id, configuration dict)``; its result is one flat row per run: the
status (``completed``, ``stopped`` with the time and cause, ``refused`` with the message of the
configuration error, ``failed`` with the error a run raised, e.g. a plugin's step) and every
metric of :func:`robotfb.analysis.metrics.compute_metrics`. A run that fails is that run's row,
not the end of its task or of the sweep.

Local worker processes, and the workers of ``--cluster local`` (a worker plugin), die with this
process, however it ends (SIGKILL and SIGTERM included): each asks the kernel for SIGKILL when its
parent dies and watches its parent's pid. On Ctrl-C the running
tasks get :data:`GRACE` seconds to finish (their rows are kept); then the workers are ended.
A ``--cluster`` address is checked and connected to by :mod:`robotfb.explore.cluster` (bounded
waits, one line for every way it fails).
The runs of a task go through :func:`robotfb.sim.batch.run_many` in chunks of at most
:data:`CHUNK` runs (:data:`CHUNK_ONE_THREAD` on one thread; their time series are dropped
once the metrics are taken) that share their robots (:class:`robotfb.sim.build.BuildCache`).
Because every backend runs the same function on the same configurations, a run's metrics do
not depend on where it ran (tested bit for bit, the wall time aside).

A run refused on a cluster's worker is checked again here: when this process would not refuse
it (a file or a plugin the worker lacks, another working directory), the sweep stops with one
error naming the run and the worker's message (:class:`~robotfb.errors.RobotfbError`, exit 2
from the CLI) instead of writing a ``refused`` row that depends on where the run went.
"""

from __future__ import annotations

import math
import os
import signal
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import Any

import numpy as np

from robotfb.errors import RobotfbError

CHUNK = 32
"""Runs per :func:`run_many` call inside a task run on several threads (bounds the memory of
time series)."""
CHUNK_ONE_THREAD = 4
"""Runs per :func:`run_many` call inside a task run on one thread (a worker process): few, so
that the series of the runs between two calls stay in the CPU's caches (measured 7% less CPU
per paper run than 32: benchmarks/profile_sweep.py)."""
GRACE = 0.5
"""Seconds the running local tasks get after Ctrl-C before their workers are ended."""

Item = tuple[int, dict[str, Any]]
Row = dict[str, Any]


def metric_names() -> list[str]:
    """The metric keys of a run (those of ``compute_metrics`` minus the status fields)."""
    from robotfb.analysis.metrics import compute_metrics
    from robotfb.sim.result import SimResult

    z = np.zeros((2, 1))
    res = SimResult(np.array([0.0, 1.0]), z, z, z, z, z, z, z, z, wall_time=1.0)
    skip = {"completed", "stop_time", "stop_cause"}
    return [k for k in compute_metrics(res) if k not in skip]


def _row(run_id: int, res: Any, transient: float, names: Sequence[str]) -> Row:
    from robotfb.analysis.metrics import compute_metrics

    m = compute_metrics(res, transient=transient)
    row: Row = {
        "run": run_id,
        "status": "completed" if res.completed else "stopped",
        "stop_time": res.stop_time,
        "message": res.stop_cause or "",
    }
    for k in names:
        v = m.get(k)
        row[k] = v if isinstance(v, int) else float(v) if isinstance(v, float) else math.nan
    return row


def refused_row(run_id: int, message: str, names: Sequence[str], status: str = "refused") -> Row:
    """The row of a run whose configuration was refused (or, ``status="failed"``, whose run
    raised)."""
    one_line = "; ".join(x.strip() for x in message.splitlines() if x.strip())
    row: Row = {"run": run_id, "status": status, "stop_time": None, "message": one_line}
    row.update({k: math.nan for k in names})
    return row


def failure_text(exc: BaseException) -> str:
    """One line for an error a run raised: its type and message."""
    text = str(exc).strip()
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _error_row(rid: int, exc: BaseException, names: Sequence[str]) -> Row:
    from robotfb.registry import PluginError

    if isinstance(exc, RobotfbError) and not isinstance(exc, PluginError):
        return refused_row(rid, str(exc), names)
    return refused_row(rid, failure_text(exc), names, "failed")


def run_rows(
    items: Sequence[Item], transient: float = 10.0, threads: int | None = None
) -> tuple[list[Row], float]:
    """Run a task: every configuration, in :data:`CHUNK`-sized :func:`run_many` calls.

    Parameters
    ----------
    items : sequence of (int, dict)
        Run ids and configuration dicts.
    transient : float
        End of the transient for ``rms_abs_e_transient`` / ``rms_abs_e_rest``, s.
    threads : int, optional
        Threads of :func:`run_many` (default: every core).

    Returns
    -------
    rows : list of dict
        One row per item, in order.
    seconds : float
        Wall time of the task, s.
    """
    from robotfb.sim.batch import run_many
    from robotfb.sim.build import BuildCache

    t0 = time.perf_counter()
    names = metric_names()
    cache = BuildCache()  # the task's runs share their robots (built once)
    rows: list[Row] = []
    size = CHUNK_ONE_THREAD if threads == 1 else CHUNK
    for start in range(0, len(items), size):
        chunk = items[start : start + size]
        try:
            # inlined drivers (bind=False): a chunk is a part of a sweep whose size it does
            # not know, and a long sweep gains more from the faster samples
            results: list[Any] = run_many(
                [d for _, d in chunk], workers=threads, bind=False, cache=cache
            )
        except Exception:  # a run raised: run them one by one, the failing one is its row
            results = []
            for _, d in chunk:
                try:
                    results.append(run_many([d], workers=threads, bind=False, cache=cache)[0])
                except Exception as exc:  # a plugin's failure outside its run: named
                    from robotfb.registry import attribute_loaded

                    results.append(attribute_loaded(exc, "during the run") or exc)
        for (rid, _), res in zip(chunk, results, strict=True):
            if isinstance(res, Exception):  # refused at build or by the size check, or failed
                rows.append(_error_row(rid, res, names))
            else:
                rows.append(_row(rid, res, transient, names))
    return rows, time.perf_counter() - t0


def client_refusal(data: dict[str, Any]) -> str | None:
    """Why this process refuses a run's configuration (as a worker would: parse, build, size
    check), or None when it would run it."""
    from robotfb.config import parse_config
    from robotfb.sim import engine
    from robotfb.sim.build import build

    try:
        setup = build(parse_config(data))
        engine.check_size(setup, engine.compiled(setup))
    except RobotfbError as exc:
        return str(exc)
    return None


def check_refusals(rows: Sequence[Row], items: Sequence[Item]) -> None:
    """Raise when a worker refused a run that this process would run (module docstring).

    Raises
    ------
    RobotfbError
        Naming the first such run and the worker's message.
    """
    data = dict(items)
    for row in rows:
        if row["status"] == "refused" and client_refusal(data[row["run"]]) is None:
            raise RobotfbError(
                f"run {row['run']} was refused on its worker but not here: {row['message']} "
                "(the worker's files, plugins or working directory differ from this process's;"
                " the rows written so far are kept, --resume continues)"
            )


# ----------------------------------------------------------------------------------------------
# backends


def _ignore_sigint(parent: int | None = None) -> None:  # pragma: no cover - in workers
    from robotfb.sim.batch import die_with_parent

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    die_with_parent(parent)


class _Backend:
    """Submit tasks, wait for some, cancel the rest."""

    parallel = 1
    cancel_running = False
    #: the tasks run in another environment: its refusals are checked here (check_refusals)
    remote = False

    def submit(self, items: list[Item], transient: float) -> Any:
        raise NotImplementedError

    def wait(self, futures: Sequence[Any], timeout: float) -> list[Any]:
        raise NotImplementedError

    def result(self, fut: Any) -> tuple[list[Row], float]:
        return fut.result()

    def cancel(self, futures: Sequence[Any]) -> None:
        for f in futures:
            f.cancel()

    def close(self, abort: bool = False) -> None:
        """Release the backend; ``abort``: end running tasks rather than wait for them."""


class _Inline(_Backend):
    """Tasks run in this process (threads of run_many), one at a time, on submit."""

    def __init__(self, threads: int | None) -> None:
        self.threads = threads

    def submit(self, items: list[Item], transient: float) -> Any:
        from concurrent.futures import Future

        fut: Future = Future()
        fut.set_result(run_rows(items, transient, self.threads))
        return fut

    def wait(self, futures: Sequence[Any], timeout: float) -> list[Any]:
        return list(futures)


class _Processes(_Backend):
    """Local worker processes, one run_many thread each (no GIL contention)."""

    def __init__(self, jobs: int) -> None:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
        self.pool = ProcessPoolExecutor(
            jobs, mp_context=ctx, initializer=_ignore_sigint, initargs=(os.getpid(),)
        )
        self.parallel = jobs

    def submit(self, items: list[Item], transient: float) -> Any:
        return self.pool.submit(run_rows, items, transient, 1)

    def wait(self, futures: Sequence[Any], timeout: float) -> list[Any]:
        from concurrent.futures import FIRST_COMPLETED
        from concurrent.futures import wait as cf_wait

        done, _ = cf_wait(futures, timeout=timeout, return_when=FIRST_COMPLETED)
        return list(done)

    def close(self, abort: bool = False) -> None:
        if abort:  # Ctrl-C or an error: the running tasks' rows are not waited for
            for proc in list(getattr(self.pool, "_processes", {}).values()):
                if proc.is_alive():
                    proc.kill()
        self.pool.shutdown(wait=True, cancel_futures=True)


class _Dask(_Backend):
    """A Dask distributed cluster: ``local`` starts a LocalCluster, else connect to ADDRESS."""

    cancel_running = True
    remote = True

    def __init__(self, address: str | Any, jobs: int | None = None) -> None:
        from distributed import Client

        self.cluster = None
        from robotfb.explore import cluster

        if isinstance(address, str) and address != "local":
            cluster.check_address(address)
        if isinstance(address, str) and address == "local":
            self.cluster, self.client = cluster.local(jobs or os.cpu_count() or 1)
        elif isinstance(address, str):
            self.client = cluster.connect(address)
        else:  # an existing Client or cluster object (tests, scripts)
            self.client = address if isinstance(address, Client) else Client(address)
        self.owns_client = isinstance(address, str)
        self.parallel = max(sum(self.client.nthreads().values()), 1)

    def submit(self, items: list[Item], transient: float) -> Any:
        return self.client.submit(run_rows, items, transient, 1, pure=False)

    def wait(self, futures: Sequence[Any], timeout: float) -> list[Any]:
        from distributed import wait as dwait

        try:
            done, _ = dwait(list(futures), timeout=timeout, return_when="FIRST_COMPLETED")
        except TimeoutError:
            return []
        return list(done)

    def cancel(self, futures: Sequence[Any]) -> None:
        if futures:
            self.client.cancel(list(futures))

    def close(self, abort: bool = False) -> None:
        if self.owns_client:
            self.client.close()
            if self.cluster is not None:
                self.cluster.close()


def backend(cluster: str | Any | None, jobs: int | None) -> _Backend:
    """The backend for ``--cluster`` (None: local) and ``--jobs`` (1: this process)."""
    if cluster is not None:
        return _Dask(cluster, jobs)
    n = jobs or os.cpu_count() or 1
    return _Inline(None) if n == 1 else _Processes(n)


def task_size(total: int, parallel: int, cap: int = 250) -> int:
    """Runs per cluster task: equal tasks, a multiple of the workers, at most ``cap`` runs."""
    if total <= 0:
        return 1
    per_round = parallel * max(math.ceil(total / (parallel * cap)), 1)
    return max(math.ceil(total / per_round), 1)


def execute(
    items: Iterable[Item],
    be: _Backend,
    on_rows: Callable[[list[Row]], None],
    *,
    transient: float = 10.0,
    stop: Callable[[], bool] = lambda: False,
    fixed_size: int | None = None,
    target_seconds: float = 0.25,
) -> bool:
    """Run every item on a backend, calling ``on_rows`` with each finished task's rows.

    Task sizes: ``fixed_size`` when given (clusters), else adapted so that a task takes about
    ``target_seconds`` (so ``stop`` is honoured within about that time: running tasks finish
    and are kept, queued ones are cancelled; a cluster's running tasks are cancelled too).

    Returns
    -------
    bool
        True when every item ran, False when ``stop`` ended it early.
    """
    it: Iterator[Item] = iter(items)
    size = fixed_size or 2
    per_run: float | None = None
    inflight: dict[Any, list[Item]] = {}
    finished = True
    clean = False
    try:
        while True:
            if stop():
                finished = False
                break
            while len(inflight) < 2 * be.parallel:
                if fixed_size is None and per_run is not None:
                    size = int(min(max(target_seconds / max(per_run, 1e-6), 1), 256))
                chunk = [x for _, x in zip(range(size), it, strict=False)]
                if not chunk:
                    break
                fut = be.submit(chunk, transient)
                inflight[fut] = chunk
            if not inflight:
                break
            for fut in be.wait(list(inflight), timeout=0.1):
                task = inflight.pop(fut)
                n = len(task)
                try:
                    rows, seconds = be.result(fut)
                except Exception as exc:  # a worker that died, lacks robotfb, ...
                    raise RobotfbError(
                        f"a task of {n} runs failed on its worker: {type(exc).__name__}: {exc}"
                        " (the rows written so far are kept; --resume continues)"
                    ) from exc
                per_run = seconds / max(n, 1)
                if be.remote:
                    check_refusals(rows, task)
                on_rows(rows)
                if stop():
                    break
        if not finished and inflight:
            be.cancel(list(inflight))
            if not be.cancel_running:  # keep the rows of tasks that end within GRACE s
                pending = [f for f in inflight if not f.cancelled()]
                deadline = time.monotonic() + GRACE
                while pending and time.monotonic() < deadline:
                    for fut in be.wait(pending, timeout=max(deadline - time.monotonic(), 0.0)):
                        pending.remove(fut)
                        try:
                            on_rows(be.result(fut)[0])
                        except Exception:  # a cancelled or broken task: its runs are not kept
                            pass
        clean = finished
    finally:
        be.close(abort=not clean)
    return finished
