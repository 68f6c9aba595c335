"""``robotfb warmup``: compile what a set of robots and observers needs into numba's cache.

Each combination of a robot and an observer runs one sample on the compiled engine in a
worker process (``--jobs`` at a time), which compiles (or finds in the cache) the robot
family's kernels, the observer's kernels and the driver of their combination, and, when more
than one observer is prepared, the bound driver that the observers of a comparison share
(:data:`robotfb.sim.engine.BIND_MODE`) with the observer's bound step. The family of
each robot is compiled first (one job per robot), then the other combinations, so that no two
workers compile the same kernels. A later run of any of these combinations loads its code from
the cache (``NUMBA_CACHE_DIR``, or ``__pycache__`` next to the sources): a lab can prepare a
machine, and CI can cache the directory.
"""

from __future__ import annotations

import os
import signal
import threading
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import replace
from typing import Annotated, Any

import typer

from robotfb.cli.common import Scenario, _user_errors, jobs_limit, scenario_command


def _warm(data: dict[str, Any], bound: bool = False) -> tuple[str, int, float]:
    """Worker: build the run of ``data`` and run its first sample compiled (inlined, then
    bound when ``bound``); returns (outcome, kernels compiled in this process, seconds)."""
    from numba.core import event

    compiled = [0]

    class _Count(event.Listener):
        def on_start(self, ev: Any) -> None:
            pass

        def on_end(self, ev: Any) -> None:
            compiled[0] += 1

    event.register("numba:compile", _Count())
    t0 = time.perf_counter()
    try:
        from robotfb.config import RunConfig
        from robotfb.sim import engine
        from robotfb.sim.build import build

        setup = build(RunConfig.model_validate(data))
        why = engine.unsupported(setup)
        if why is not None:
            return f"nothing to compile ({why})", 0, time.perf_counter() - t0
        engine.run_setup(setup, compiled=True)
        if bound:
            engine.run_setup(setup, compiled=True, bind=True)
    except Exception as exc:  # a plugin's failure: this combination's row, not the end
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        return f"failed: {type(exc).__name__}: {msg}", compiled[0], time.perf_counter() - t0
    return "ok", compiled[0], time.perf_counter() - t0


def plan(robots: list[str], observers: list[str]) -> list[list[tuple[str, str]]]:
    """The combinations in two waves: each robot with the first observer (its family's
    kernels), then every other combination, robot by robot (concurrent jobs then compile
    different observers)."""
    first = [(r, observers[0]) for r in robots]
    rest = [(r, o) for r in robots for o in observers[1:]]
    return [w for w in (first, rest) if w]


@scenario_command(name="warmup", omit=("robot", "observer", "duration"))
def warmup(
    scenario: Scenario,
    robot: Annotated[
        list[str] | None,
        typer.Option(
            "--robot",
            "-r",
            help="Robot to prepare (repeat; robotfb robots or urdf:PATH).",
            show_default="planar2",
        ),
    ] = None,
    observer: Annotated[
        list[str] | None,
        typer.Option(
            "--observer",
            "-o",
            help="Observer to prepare (repeat).",
            show_default="every registered observer",
        ),
    ] = None,
    jobs: Annotated[
        int | None,
        typer.Option(
            "--jobs",
            "-j",
            min=1,
            callback=jobs_limit,
            help="Worker processes (at most 4 per CPU).",
            show_default="the number of CPUs",
        ),
    ] = None,
) -> None:
    """Compile the kernels and drivers of robots x observers into the cache, in parallel."""
    import multiprocessing as mp

    from robotfb import registry
    from robotfb.config import RunConfig
    from robotfb.sim.precompile import cpus

    robots = list(dict.fromkeys(robot or ["planar2"]))
    with _user_errors():
        observers = list(dict.fromkeys(observer or registry.observers.names()))
        data: dict[tuple[str, str], dict[str, Any]] = {}
        from robotfb.sim.build import build

        for r in robots:
            for o in observers:
                cfg, source = replace(scenario, robot=r, observer=o).load()
                if r == robots[0] or o == observers[0]:  # every name and option, checked here
                    build(cfg, source)
                dumped = cfg.model_dump(exclude_unset=True)
                dumped.setdefault("simulation", {})["duration"] = cfg.simulation.dt  # 1 sample
                RunConfig.model_validate(dumped)
                data[(r, o)] = dumped
    n_jobs = jobs or cpus()
    waves = plan(robots, observers)
    total = sum(len(w) for w in waves)
    cache = os.environ.get("NUMBA_CACHE_DIR") or "__pycache__ next to the sources"
    typer.echo(f"warming {total} combinations ({len(robots)} robots x {len(observers)} "
               f"observers) on {n_jobs} processes into {cache}")  # fmt: skip
    t0 = time.perf_counter()
    done = failed = 0
    # spawned workers: each reads NUMBA_CACHE_DIR afresh and compiles in its own process; they
    # ignore Ctrl-C (a terminal sends it to them too) and die with this process
    from robotfb.explore.runner import _ignore_sigint

    pool = ProcessPoolExecutor(
        max_workers=n_jobs, mp_context=mp.get_context("spawn"), initializer=_ignore_sigint,
        initargs=(os.getpid(),),
    )  # fmt: skip
    main = threading.current_thread() is threading.main_thread()
    old = signal.signal(signal.SIGINT, signal.default_int_handler) if main else None
    try:
        for wave in waves:
            futs = {pool.submit(_warm, data[c], len(observers) > 1): c for c in wave}
            for fut in as_completed(futs):
                r, o = futs[fut]
                outcome, n, dt = fut.result()
                done += 1
                failed += outcome.startswith("failed")
                what = f"compiled {n} functions" if n else "loaded from the cache"
                if outcome != "ok":
                    what = outcome
                typer.echo(f"[{done}/{total}] {r} + {o}: {what} ({dt:.1f} s)")
    except KeyboardInterrupt:  # Ctrl-C: the compiles under way are ended, not waited for
        if main:
            signal.signal(signal.SIGINT, old)
        for proc in list(getattr(pool, "_processes", {}).values()):
            if proc.is_alive():
                proc.kill()
        pool.shutdown(wait=True, cancel_futures=True)
        typer.echo(
            f"interrupted after {time.perf_counter() - t0:.1f} s: {done} of {total} "
            "combinations are in the cache (warmup again does the rest)",
            err=True,
        )
        from robotfb.cli.sweep import exit_interrupted

        exit_interrupted()
    finally:
        if main:
            signal.signal(signal.SIGINT, old)
    pool.shutdown(wait=True)
    typer.echo(
        f"done in {time.perf_counter() - t0:.1f} s" + (f", {failed} failed" if failed else "")
    )
    if failed:
        raise typer.Exit(1)
