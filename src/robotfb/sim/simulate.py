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

import numpy as np

from robotfb.config import RunConfig
from robotfb.errors import ConfigError
from robotfb.robots.base import Array
from robotfb.sim.build import Setup, build
from robotfb.sim.result import SimResult


def settings_of(setup: Setup) -> dict[str, Any]:
    """Every setting of the run (defaults and the paper's missing values included)."""
    cfg = setup.config
    sim = cfg.simulation
    g = setup.gains
    gains = g.as_dict()
    gains["Ko2 source"] = "derived: alpha (Ko1 - alpha I)" if cfg.gains.Ko2 is None else "given"
    out = {
        "robot": setup.plant.name,
        "robot parameters": setup.plant.describe(),
        "trajectory": setup.trajectory.name,
        "trajectory parameters": setup.trajectory.describe(),
        "observer": setup.observer.name,
        "observer parameters": setup.observer.describe(),
        "gains": gains,
        "dt [s] (sample period, not in the paper)": sim.dt,
        "duration [s]": sim.duration,
        "integrator": f"{sim.integrator} x {sim.substeps} per sample, torque held (ZOH)",
        "initial": {
            "q0 [rad]": setup.q0.tolist(),
            "dq0 [rad/s]": setup.dq0.tolist(),
            "observer start": setup.observer_start,
            "qh0 [rad] (not in the paper)": setup.qh0.tolist(),
            "y0 [rad/s] (not in the paper)": setup.y0.tolist(),
        },
        "sensing": setup.sensor.describe(),
        "torque limit [N m]": "none" if setup.torque_limit is None else setup.torque_limit.tolist(),
        "stop": {"state_bound": cfg.stop.state_bound, "max_condition": cfg.stop.max_condition},
    }
    if setup.defaults:
        out["robot defaults"] = dict(setup.defaults)
    return out


def _fmt_vec(name: str, v: np.ndarray, unit: str) -> str:
    i = int(np.argmax(np.abs(v)))
    return f"{name}{i + 1} = {v[i]:.4g} {unit}"


def stop_cause(
    rule: str,
    setup: Setup,
    *,
    q: Array | None = None,
    v: Array | None = None,
    tau: Array | None = None,
    value: float = 0.0,
    sigma_min: float = 0.0,
) -> str:
    """The message of a stop rule, the same for both loops.

    ``rule`` is ``singular`` (``value`` = cond(J)), ``tau``, ``plant``, ``mass``, ``observer``,
    ``dq``, ``q`` or ``observer_bound`` (``value`` = the largest observer state).
    """
    stop, obs = setup.config.stop, setup.observer.name
    bound = f"state beyond bound {stop.state_bound:g}"
    if rule == "singular":
        return (
            f"Jacobian near singular: cond(J) = {value:.3g} > {stop.max_condition:.3g} "
            f"(smallest singular value {sigma_min:.3g})"
        )
    if rule == "tau":
        return f"non-finite torque ({_fmt_vec('tau', tau, 'N m')})"  # type: ignore[arg-type]
    if rule == "plant":
        return "non-finite plant state (q or q')"
    if rule == "mass":
        return (
            "the plant's forward dynamics failed: its mass matrix M(q) is not positive "
            f"definite ({_fmt_vec('q', q, 'rad')})"  # type: ignore[arg-type]
        )
    if rule == "observer":
        return f"non-finite {obs} observer state"
    if rule == "dq":
        return f"{bound}: {_fmt_vec('dq', v, 'rad/s')}"  # type: ignore[arg-type]
    if rule == "q":
        return f"{bound}: {_fmt_vec('q', q, 'rad')}"  # type: ignore[arg-type]
    return f"{obs} observer {bound} (max {value:.3g})"


def reference_grid(setup: Setup, n_steps: int) -> tuple[Array, Array, Array]:
    """``xd, xd', xd''`` at every sample ``k dt``, k = 0..n_steps, as (n_steps + 1, m) arrays."""
    ts = np.arange(n_steps + 1) * setup.config.simulation.dt
    xd, xd1, xd2 = setup.trajectory.derivatives(ts, 2)
    return (np.ascontiguousarray(xd.T), np.ascontiguousarray(xd1.T), np.ascontiguousarray(xd2.T))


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
    from robotfb.api import as_config

    cfg, source = as_config(config, source)
    setup = build(cfg, source)
    return run(setup, progress=progress)


def run(setup: Setup, *, progress: Callable[[float], None] | None = None) -> SimResult:
    """Run the sampled closed loop of a built :class:`Setup` on the engine it asks for.

    ``[simulation] engine = "auto"`` takes the compiled driver when every block has kernels
    and the generic Python loop otherwise (:mod:`robotfb.sim.engine`); ``"fast"`` refuses a run
    it cannot compile, ``"reference"`` always takes the Python loop.

    Raises
    ------
    robotfb.errors.ConfigError
        For ``engine = "fast"`` on a run with a block without kernels, or a run too large to
        finish (see :func:`robotfb.sim.engine.check_size`).
    """
    res = _run(setup, progress)
    from robotfb.config_toml import config_data

    res.config = config_data(setup.config)  # the resolved configuration, for saved runs
    return res


def _run(setup: Setup, progress: Callable[[float], None] | None) -> SimResult:
    from robotfb.sim import engine

    mode = setup.config.simulation.engine
    why = engine.unsupported(setup)
    if mode == "fast" and why is not None:
        raise ConfigError(f'[simulation -> engine] "fast" is not available: {why}')
    compiled = mode != "reference" and why is None
    res = engine.run_setup(setup, compiled=compiled, progress=progress)
    if progress is not None:
        progress(1.0)
    return res
