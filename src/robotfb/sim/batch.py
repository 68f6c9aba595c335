"""Many runs in one call: different gains, seeds or initial conditions, on every core.

Runs that the compiled loop covers execute on a thread pool (the kernel releases the GIL, so
the threads run in parallel) and share the evaluation of their trajectory on the sample grid.
The others (plugin robots and observers written in Python) run on the reference loop in worker
processes, one per core, when there are several of them.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from typing import Any

from robotfb.config import RunConfig, parse_config
from robotfb.sim.build import Setup, build
from robotfb.sim.result import SimResult


def _setup(cfg: RunConfig | dict[str, Any]) -> Setup:
    return build(cfg if isinstance(cfg, RunConfig) else parse_config(cfg))


def simulate_batch(
    configs: Sequence[RunConfig | dict[str, Any]], *, workers: int | None = None
) -> list[SimResult]:
    """Simulate every configuration; results in the same order.

    Parameters
    ----------
    configs : sequence of RunConfig or dict
        The runs (e.g. the paper scenario with different gains or seeds).
    workers : int, optional
        Threads for the compiled runs; default: the number of CPU cores.

    Raises
    ------
    robotfb.errors.ConfigError
        For an invalid configuration (before any run starts).
    """
    from robotfb.sim import fast
    from robotfb.sim.simulate import reference_grid, run

    setups = [_setup(c) for c in configs]
    compiled = [
        s.config.simulation.engine != "reference" and fast.unsupported(s) is None for s in setups
    ]
    grids: dict[str, Any] = {}

    def grid(s: Setup) -> Any:
        sim = s.config.simulation
        key = repr((s.trajectory.name, s.trajectory.describe(), sim.dt, sim.duration))
        if key not in grids:
            grids[key] = reference_grid(s, sim.n_steps)
        return grids[key]

    results: list[SimResult | None] = [None] * len(setups)
    idx = [i for i, c in enumerate(compiled) if c]
    if idx:
        # the first run compiles the kernel (or loads it from numba's cache), once
        results[idx[0]] = fast.run_fast(setups[idx[0]], grid(setups[idx[0]]))
        work = [(i, grid(setups[i])) for i in idx[1:]]
        if work:
            with ThreadPoolExecutor(max_workers=workers or os.cpu_count() or 1) as pool:
                done = pool.map(lambda item: fast.run_fast(setups[item[0]], item[1]), work)
                for (i, _), res in zip(work, done, strict=True):
                    results[i] = res
    slow = [i for i, c in enumerate(compiled) if not c]
    n_proc = min(len(slow), workers or os.cpu_count() or 1)
    if n_proc > 1:
        import multiprocessing as mp

        ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
        data = [setups[i].config.model_dump(exclude_unset=True) for i in slow]
        with ProcessPoolExecutor(max_workers=n_proc, mp_context=ctx) as pool:
            for i, res in zip(slow, pool.map(_run_config, data), strict=True):
                results[i] = res
    else:
        for i in slow:
            results[i] = run(setups[i])
    return [r for r in results if r is not None]


def _run_config(data: dict[str, Any]) -> SimResult:
    """Worker-process side of :func:`simulate_batch`: build and run one configuration."""
    from robotfb.sim.simulate import run

    return run(build(RunConfig.model_validate(data)))
