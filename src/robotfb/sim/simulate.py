"""The sampled closed loop of the paper's block diagram.

At each sample ``t_k = k dt`` (``dt`` the control period):

1. the encoders measure ``q_k`` (quantization, noise and delay of :mod:`robotfb.sim.sensing`);
2. the controller forms the task quantities (x, J, e, w = J^{-1}(xd' + alpha e)) from ``q_k``;
3. the observer gives ``qh_k``, ``qh'_k`` and advances its state to ``t_{k+1}``;
4. the controller computes ``tau_k`` by (37), saturated to ``[actuation] torque_limit``;
5. the plant (12) is integrated in continuous time from ``t_k`` to ``t_{k+1}`` with ``tau_k``
   held (zero-order hold), by ``substeps`` steps of RK4 (default) or semi-implicit Euler.

Stop rules end a diverging run early with its time and cause: a non-finite value, a state beyond
``[stop] state_bound``, or ``cond(J) > [stop] max_condition`` (near-singular Jacobian; smallest
singular value reported). The partial time series is kept.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from robotfb.config import RunConfig
from robotfb.sim.build import Setup, as_setup
from robotfb.sim.result import SimResult


def simulate(
    config: RunConfig | dict[str, Any] | str | Path | None = None,
    *,
    source: str | None = None,
    progress: Callable[[float], None] | None = None,
) -> SimResult:
    """Simulate the closed loop of a run configuration.

    Parameters
    ----------
    config : RunConfig, dict, str, Path or None
        The run; None is the paper's Section V scenario. A dict is validated as a RunConfig,
        a path read as a TOML file.
    source : str, optional
        Name of the file the configuration came from, for error messages.
    progress : callable, optional
        Called with the completed fraction (0..1) about a hundred times per run.

    Returns
    -------
    SimResult
        The time series, settings and how the run ended (``completed``, ``stop_cause``).

    Raises
    ------
    robotfb.errors.ConfigError
        For an invalid configuration.
    """
    return run(as_setup(config, source), progress=progress)


def run(setup: Setup, *, progress: Callable[[float], None] | None = None) -> SimResult:
    """Run the sampled closed loop of a built :class:`Setup` on the engine it asks for.

    ``[simulation] engine = "auto"`` takes the compiled driver when every block has kernels
    and the generic Python loop otherwise (:func:`robotfb.sim.engine.compiled`); ``"fast"``
    refuses a run it cannot compile, ``"reference"`` always takes the Python loop. The result
    carries the resolved configuration (``config``), for saved runs.

    Raises
    ------
    robotfb.errors.ConfigError
        For ``engine = "fast"`` on a run with a block without kernels, or a run too large to
        finish (see :func:`robotfb.sim.engine.check_size`).
    """
    from robotfb import registry
    from robotfb.sim import engine

    with registry.blame(setup.blocks.plugins()):
        res = engine.run_setup(setup, compiled=engine.compiled(setup), progress=progress)
    if progress is not None:
        progress(1.0)
    return res
