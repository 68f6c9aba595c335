"""robotfb: output-feedback task-space tracking control of robot manipulators.

Implements the dynamic-model-free joint-velocity observer (24)-(25) and the model-based
task-space controller (37) of Cobanoglu, Cetin, Tatlicioglu and Zergeroglu, "A Dynamic Model
Free Observer Based Output Feedback Tracking Control of Robot Manipulators in Task-Space".

The library API is importable without the CLI::

    from robotfb import RunConfig, simulate
    result = simulate(RunConfig())          # the paper's Section V scenario
    print(result.metrics()["final_abs_e"])

``simulate``, ``check_gains`` and ``compare`` take a run the same way: a dict, a RunConfig, a
TOML path or None (:mod:`robotfb.api`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

__all__ = ["RunConfig", "SimResult", "__version__", "check_gains", "compare", "simulate"]

if TYPE_CHECKING:  # pragma: no cover
    from robotfb.api import check_gains, compare
    from robotfb.config import RunConfig
    from robotfb.sim.result import SimResult
    from robotfb.sim.simulate import simulate


def __getattr__(name: str) -> Any:
    # Lazy so that `import robotfb` (and `robotfb --help`) stays cheap.
    if name == "RunConfig":
        from robotfb.config import RunConfig

        return RunConfig
    if name == "simulate":
        from robotfb.sim.simulate import simulate

        return simulate
    if name in ("check_gains", "compare"):
        from robotfb import api

        return getattr(api, name)
    if name == "SimResult":
        from robotfb.sim.result import SimResult

        return SimResult
    raise AttributeError(f"module 'robotfb' has no attribute {name!r}")
