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

import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from robotfb.config import RunConfig
from robotfb.errors import ConfigError
from robotfb.robots.base import Array, singular_values
from robotfb.sim.build import Setup, build, task_dim
from robotfb.sim.integrators import INTEGRATORS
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
            "observer_init": cfg.initial.observer_init,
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

    ``rule`` is ``singular`` (``value`` = cond(J)), ``tau``, ``plant``, ``observer``, ``dq``,
    ``q`` or ``observer_bound`` (``value`` = the largest observer state).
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

    ``[simulation] engine = "auto"`` takes the compiled loop of :mod:`robotfb.sim.fast` when it
    covers the run and the reference loop (:func:`run_reference`) otherwise.

    Raises
    ------
    robotfb.errors.ConfigError
        For ``engine = "fast"`` on a run the compiled loop does not cover.
    """
    res = _run(setup, progress)
    from robotfb.config_toml import config_data

    res.config = config_data(setup.config)  # the resolved configuration, for saved runs
    return res


def _run(setup: Setup, progress: Callable[[float], None] | None) -> SimResult:
    engine = setup.config.simulation.engine
    if engine != "reference":
        from robotfb.sim import fast

        why = fast.unsupported(setup)
        if why is None:
            if progress is not None:
                progress(0.0)
            res = fast.run_fast(setup)
            if progress is not None:
                progress(1.0)
            return res
        if engine == "fast":
            raise ConfigError(f'[simulation -> engine] "fast" is not available: {why}')
    res = run_reference(setup, progress=progress)
    res.settings["engine"] = "reference (numpy)"
    return res


def run_reference(setup: Setup, *, progress: Callable[[float], None] | None = None) -> SimResult:
    """The reference (numpy) sampled closed loop of a built :class:`Setup`."""
    cfg = setup.config
    sim, stop = cfg.simulation, cfg.stop
    n, dt = setup.n, sim.dt
    n_steps = sim.n_steps
    every = sim.record_every
    m = n_steps // every + 1
    nt = task_dim(setup.model)
    rec = {k: np.empty((m, n)) for k in ("q", "dq", "qh", "dqh", "tau")}
    rec.update({k: np.empty((m, nt)) for k in ("x", "xd", "e")})
    t_rec = np.empty(m)

    plant, ctrl, obs = setup.plant, setup.controller, setup.observer
    f = plant.forward_dynamics
    integ = INTEGRATORS[sim.integrator]
    h, sub = dt / sim.substeps, sim.substeps
    bound, max_cond = stop.state_bound, stop.max_condition
    tick = max(n_steps // 100, 1)

    XD, XD1, XD2 = reference_grid(setup, n_steps)
    sensor = setup.sensor.fresh()
    ideal = sensor.ideal
    limit = setup.torque_limit
    q, v = setup.q0.copy(), setup.dq0.copy()
    tau = np.zeros(n)  # the torque applied before t = 0 (for observers that use it)
    state = obs.init(sensor.fresh().read(q), setup.qh0, setup.y0)
    cause: str | None = None
    stop_time: float | None = None
    j = 0
    wall0 = time.perf_counter()
    for k in range(n_steps + 1):
        t = k * dt
        q_meas = sensor.read(q)
        try:
            ctx = ctrl.context(t, q_meas, tau, v, (XD[k], XD1[k], XD2[k]))
            sv = singular_values(ctx.J)
        except np.linalg.LinAlgError:  # exactly singular J: report it like a near-singular one
            sv = singular_values(plant.kinematics(q_meas)[1])
        if sv[-1] <= sv[0] / max_cond:
            cond = sv[0] / sv[-1] if sv[-1] > 0 else math.inf
            cause = stop_cause("singular", setup, value=cond, sigma_min=sv[-1])
            stop_time = t
            break
        state_next, qh, qh_dot = obs.step(state, q_meas, ctx)
        tau = ctrl.torque(ctx, q_meas, qh, qh_dot)
        if limit is not None:
            tau = np.clip(tau, -limit, limit)
        if k % every == 0:
            t_rec[j] = t
            rec["q"][j], rec["dq"][j], rec["qh"][j], rec["dqh"][j] = q, v, qh, qh_dot
            x_true = ctx.x if ideal else plant.kinematics(q)[0]
            e_true = ctx.e if ideal else ctrl.task_error(ctx.xd, x_true)
            rec["x"][j], rec["xd"][j], rec["e"][j] = x_true, ctx.xd, e_true
            rec["tau"][j] = tau
            j += 1
        if not math.isfinite(tau.sum()):  # a NaN or inf anywhere makes the sum non-finite
            cause, stop_time = stop_cause("tau", setup, tau=tau), t
            break
        if k == n_steps:
            break
        for _ in range(sub):
            q, v = integ(f, q, v, tau, h)
        state = state_next
        t_next = (k + 1) * dt
        rule = None
        if not math.isfinite(q.sum() + v.sum()):
            rule = "plant"
        elif not math.isfinite(state.sum()):
            rule = "observer"
        elif np.abs(v).max() > bound:
            rule = "dq"
        elif np.abs(q).max() > bound:
            rule = "q"
        elif state.size and np.abs(state).max() > bound:
            rule = "observer_bound"
        if rule is not None:
            peak = float(np.max(np.abs(state))) if state.size else 0.0
            cause, stop_time = stop_cause(rule, setup, q=q, v=v, value=peak), t_next
            break
        if progress is not None and k % tick == 0:
            progress(k / n_steps)
    wall = time.perf_counter() - wall0
    if progress is not None:
        progress(1.0)
    return SimResult(
        t=t_rec[:j].copy(),
        **{key: arr[:j].copy() for key, arr in rec.items()},
        settings=settings_of(setup),
        completed=cause is None,
        stop_time=stop_time,
        stop_cause=cause,
        wall_time=wall,
    )
