"""Many runs in one call: different gains, seeds or initial conditions, on every core.

Runs that the compiled driver covers execute on a thread pool (the kernels release the GIL, so
the threads run in parallel) and share the evaluation of their trajectory on the sample grid
when it is the same trajectory (same class, the same validated options to the last bit, the
same initial pose for trajectories relative to it) on the same grid. The others (plugin blocks
written in Python) run on the generic Python loop in worker processes, one per core, when there
are several of them.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from typing import Any

import numpy as np

from robotfb.config import RunConfig
from robotfb.errors import RobotfbError
from robotfb.sim import engine
from robotfb.sim.build import BuildCache, Setup, as_setup, build, exact
from robotfb.sim.result import SimResult

#: share a trajectory grid only up to this many samples (longer runs evaluate it per chunk)
MAX_SHARED_GRID = 2_000_000


def grid_key(s: Setup) -> Any:
    """The key of a setup's trajectory grid: trajectory class, its validated options (exact),
    its initial pose ``x0`` when it has one, dt and the number of samples."""
    traj = s.blocks.trajectory
    opts = traj.options
    dumped = opts.model_dump() if hasattr(opts, "model_dump") else opts
    x0 = traj.x0
    sim = s.config.simulation
    return (
        type(traj).__module__,
        type(traj).__qualname__,
        exact(dumped),
        exact(None if x0 is None else np.asarray(x0, float)),
        exact(float(sim.dt)),
        sim.n_steps,
    )


def simulate_batch(
    configs: Sequence[RunConfig | dict[str, Any] | Setup], *, workers: int | None = None
) -> list[SimResult]:
    """Simulate every configuration; results in the same order.

    Parameters
    ----------
    configs : sequence of RunConfig, dict or Setup
        The runs (e.g. the paper scenario with different gains or seeds).
    workers : int, optional
        Threads for the compiled runs; default: the number of CPU cores.

    Raises
    ------
    robotfb.errors.ConfigError
        For an invalid configuration (before any run starts).
    """
    if isinstance(configs, str | bytes | dict) or not isinstance(configs, Sequence):
        raise TypeError(
            "simulate_batch takes a list of runs (RunConfig, dict or Setup), "
            f"got {type(configs).__name__}"
        )
    setups = [as_setup(c) for c in configs]
    for s in setups:
        engine.check_size(s, True)
    out = run_many(setups, workers=workers)
    for r in out:
        if isinstance(r, RobotfbError):
            raise r
    return out  # type: ignore[return-value]


def run_many(
    runs: Sequence[RunConfig | dict[str, Any] | Setup],
    *,
    workers: int | None = None,
    bind: bool | None = None,
    stop: Callable[[], bool] | None = None,
    cache: BuildCache | None = None,
) -> list[SimResult | RobotfbError]:
    """Run many runs: the one way every command (sweep, tune, roa, compare) runs several.

    Each run is built here unless it is a built :class:`Setup` already; a run whose
    configuration is refused (at build, or by the size check) gives its error in its place,
    and the others run. Every result carries its resolved configuration (``config``).

    Parameters
    ----------
    runs : sequence of RunConfig, dict or Setup
        The runs.
    workers : int, optional
        Threads for the compiled runs, processes for the others; default: every core.
    bind : bool, optional
        Run the compiled runs on bound kernels (:func:`shared_driver`; a caller that runs
        several observers batch by batch, such as compare, says so); default: when the runs
        hold more than one observer and the slower samples cost less than the drivers saved.
    stop : callable, optional
        Polled by each compiled run between its chunks (about 0.2 s of work): True (Ctrl-C)
        ends every run under way there, as an interrupted run (``stop_cause = "interrupted
        at t = ..."``), so that a batch of long runs stops within a chunk. Default: never.
    cache : BuildCache, optional
        The robots shared by the runs built here (:class:`robotfb.sim.build.BuildCache`) and
        the trajectory grids of their runs (the last one is kept for the next call);
        default: one for this call. A caller that runs a batch in several calls (a sweep's
        task) passes its own.

    Returns
    -------
    list of SimResult or RobotfbError
        In the order of ``runs``.
    """
    results: list[SimResult | RobotfbError | None] = [None] * len(runs)
    cache = BuildCache() if cache is None else cache
    setups: dict[int, Setup] = {}
    compiled: dict[int, bool] = {}
    for i, r in enumerate(runs):
        try:
            s = as_setup(r, cache=cache)
            compiled[i] = engine.compiled(s)
            engine.check_size(s, compiled[i])
        except RobotfbError as exc:
            results[i] = exc
            continue
        setups[i] = s
    grids = cache.grids  # this call's grids, and the last one of the cache's previous call

    def grid(s: Setup) -> Any:
        if s.config.simulation.n_steps + 1 > MAX_SHARED_GRID:
            return None
        key = grid_key(s)
        if key not in grids:
            grids[key] = engine.reference_grid(s, s.config.simulation.n_steps)
        return grids[key]

    def poll(fraction: float) -> None:  # the engine's progress call, between two chunks
        if fraction > 0 and stop is not None and stop():
            raise KeyboardInterrupt  # caught by the engine's loop: the run ends there

    idx = [i for i in setups if compiled[i]]
    if bind is None:
        bind = shared_driver([setups[i] for i in idx])

    def one(i: int, g: Any) -> SimResult | RobotfbError:
        if stop is None:
            return _run(setups[i], compiled=True, grid=g, bind=bind)
        return _run(setups[i], compiled=True, grid=g, bind=bind, progress=poll)

    if idx:
        # the first run compiles the driver (or loads it from numba's cache), once
        results[idx[0]] = one(idx[0], grid(setups[idx[0]]))
        work = [(i, grid(setups[i])) for i in idx[1:]]
        if work and _inline(workers):
            for i, g in work:
                results[i] = one(i, g)
        elif work:
            with ThreadPoolExecutor(max_workers=workers or os.cpu_count() or 1) as pool:
                done = pool.map(lambda item: one(*item), work)
                for (i, _), res in zip(work, done, strict=True):
                    results[i] = res
    if len(grids) > 1:  # kept for the next call of the batch: the last grid alone
        last = next(reversed(grids))
        kept = grids[last]
        grids.clear()
        grids[last] = kept
    slow = [i for i in setups if not compiled[i]]
    n_proc = min(len(slow), workers or os.cpu_count() or 1)
    if n_proc > 1:
        import multiprocessing as mp

        ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
        data = [setups[i].config.model_dump(exclude_unset=True) for i in slow]
        with ProcessPoolExecutor(
            max_workers=n_proc, mp_context=ctx, initializer=die_with_parent,
            initargs=(os.getpid(),),
        ) as pool:  # fmt: skip
            for i, res in zip(slow, pool.map(_run_config, data), strict=True):
                results[i] = res
    else:
        for i in slow:
            results[i] = _run(setups[i], compiled=False)
    return [r for r in results if r is not None]


def _inline(workers: int | None) -> bool:
    """Whether the compiled runs go one after the other in this thread rather than on a pool:
    one thread asked for, where Ctrl-C cannot reach a run (a worker process that ignores
    SIGINT, or a thread other than the main one), so that it ends as it would on the pool's
    thread (a pool costs about 0.1 ms per run: benchmarks/profile_sweep.py)."""
    import signal
    import threading

    if workers != 1:
        return False
    if threading.current_thread() is not threading.main_thread():
        return True
    return signal.getsignal(signal.SIGINT) is signal.SIG_IGN


#: the extra CPU time of a sample on bound kernels over the inlined driver, s (above the
#: measured 0.41 us on planar2 and 0.68 us on UR5), and the least time compiling a driver
#: takes, s (7-11 s on the quiet machine): docs/performance.md, benchmarks/bench_compile.py
BOUND_EXTRA_S = 1e-6
DRIVER_COMPILE_S = 5.0


def shared_driver(setups: Sequence[Setup]) -> bool:
    """Whether the compiled runs ``setups`` of one batch run on bound kernels
    (:data:`robotfb.sim.engine.BIND_MODE`): when they hold more than one observer and the
    slower samples cost less than the drivers saved (``samples * BOUND_EXTRA_S <
    DRIVER_COMPILE_S * (observers - 1)``), so that every observer shares one driver per robot
    family and controller instead of compiling its own (the results bit for bit the same)."""
    kinds = {(type(s.blocks.observer), getattr(s.blocks.observer, "name", "")) for s in setups}
    samples = sum(s.config.simulation.n_steps + 1 for s in setups)
    return len(kinds) > 1 and samples * BOUND_EXTRA_S < DRIVER_COMPILE_S * (len(kinds) - 1)


def die_with_parent(parent: int | None = None) -> None:  # pragma: no cover - in workers
    """Make this worker process end when its parent does, however the parent ends (SIGKILL
    included): Linux's parent-death signal, and a daemon thread that polls the parent's pid
    every 0.5 s (other systems, or a parent thread that ended). ``parent``: the parent's pid
    as the parent saw it (default: the current parent)."""
    import signal
    import threading
    import time

    parent = os.getppid() if parent is None else parent
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass
    if os.getppid() != parent:  # it died before the request
        os._exit(1)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="robotfb-parent-watch").start()


def _run(setup: Setup, **kwargs: Any) -> SimResult | RobotfbError:
    """One run of :func:`run_many`; a plugin's failure is that run's result (an error naming
    the plugin, :func:`robotfb.registry.blame`), not the end of the batch."""
    from robotfb.registry import PluginError, blame

    try:
        with blame(setup.blocks.plugins()):
            return engine.run_setup(setup, **kwargs)
    except PluginError as exc:
        return exc


def _run_config(data: dict[str, Any]) -> SimResult | RobotfbError:
    """Worker-process side of :func:`run_many`: build and run one configuration."""
    return _run(build(RunConfig.model_validate(data)), compiled=False)
