"""``robotfb stability``: local exponential stability of the sampled closed loop at its dt."""

from __future__ import annotations

from typing import Annotated, Any

import typer

from robotfb.cli.common import (
    JsonOpt,
    Scenario,
    _console,
    _user_errors,
    positive,
    scenario_command,
)


def _s(x: float | None) -> str:
    return "none" if x is None else f"{x:.4g} s"


def check_span(setup: Any, settle: float | None, horizon: float | None) -> None:
    """Refuse a ``--settle`` or ``--horizon`` that is not finite, or whose simulated time
    (settle + window, the run's duration for the one not given) cannot end in reasonable time:
    the run's own limit (:func:`robotfb.sim.engine.check_size`) applied to that span.

    Raises
    ------
    RobotfbError
        ``"--settle: why"`` (or ``--horizon``).
    """
    import dataclasses
    import math

    from robotfb.errors import ConfigError, RobotfbError
    from robotfb.sim import engine

    for flag, value in (("--settle", settle), ("--horizon", horizon)):
        if value is not None and not math.isfinite(value):
            raise RobotfbError(f"{flag} must be a finite time, s (got {value:g})")
    sim = setup.config.simulation
    span = (sim.duration if settle is None else settle) + (
        sim.duration if horizon is None else horizon
    )
    if span <= 2 * sim.duration:  # the defaults: the run's own size, checked when it is built
        return
    longer = sim.model_copy(update={"duration": span})
    probe = dataclasses.replace(
        setup, config=setup.config.model_copy(update={"simulation": longer})
    )
    try:
        engine.check_size(probe, compiled=True)
    except ConfigError as exc:
        flags = " and ".join(
            f for f, v in (("--settle", settle), ("--horizon", horizon)) if v is not None
        )
        reason = str(exc).removeprefix("[simulation] ").split("; shorten")[0]
        raise RobotfbError(f"{flags}: {span:g} s of simulated time is too long: {reason}") from None


@scenario_command(config_argument=True)
def stability(
    scenario: Scenario,
    settle: Annotated[
        float | None,
        typer.Option("--settle", min=0, help="Time run before the window, s (default: duration)."),
    ] = None,
    horizon: Annotated[
        float | None,
        typer.Option("--horizon", min=0, help="Window for an aperiodic xd, s (default: duration)."),
    ] = None,
    max_dt: Annotated[
        bool,
        typer.Option("--max-dt/--no-max-dt", help="Bisect the largest dt with rho < 1."),
    ] = True,
    roa: Annotated[
        bool,
        typer.Option("--roa/--no-roa", help="Also roa's empirical dt boundary (simulations)."),
    ] = True,
    roa_tol: Annotated[
        float,
        typer.Option(
            "--roa-tol",
            callback=positive(finite=True),
            help="roa's tolerance for a converged run (its --tol), > 0.",
        ),
    ] = 1e-3,
    json_out: JsonOpt = False,
) -> None:
    """Floquet multipliers of the sampled loop (held torque, discretised observer) at its dt.

    Exit code 0 STABLE (spectral radius < 1), 1 UNSTABLE, 2 invalid input. The method and its
    references: docs/stability.md.
    """
    with _user_errors():
        from robotfb.cli.flags import echo_json
        from robotfb.report import to_json
        from robotfb.sim.build import build
        from robotfb.theorem import floquet

        cfg, source = scenario.load()
        setup = build(cfg, source)
        check_span(setup, settle, horizon)
        res = floquet.check(setup, settle=settle, horizon=horizon)
        out = {"stability": res.as_dict()}
        if max_dt:
            out["max_dt"] = floquet.max_dt(cfg, source, settle=settle, first=res)
        if roa:
            from robotfb.explore.roa import dt_limit
            from robotfb.explore.spec import Base

            data, origins = scenario.data()
            out["roa_dt_boundary"] = dt_limit(Base.of(data, origins), tol=roa_tol)
            out["roa_dt_boundary"]["tol"] = roa_tol
        if json_out:
            echo_json(to_json(out))
            raise typer.Exit(0 if res.stable else 1)
        con = _console()
        rho = (
            f"{res.rho:.6g}" if res.log10_rho < 300 else f"10^{res.log10_rho:.4g}"
        )  # overflowing multipliers are shown by their exponent
        con.print(f"sampled loop at dt = {res.dt:g} s: {res.note}", markup=False)
        con.print(
            f"window [{res.window[0]:.6g}, {res.window[1]:.6g}] s ({res.samples} samples), "
            f"state [q; q'; tau; observer state]: {3 * setup.n + setup.blocks.observer.state_size}"
            " components",
            markup=False,
        )
        con.print(
            "largest |multipliers| (log10): " + ", ".join(f"{m:.4g}" for m in res.top),
            markup=False,
        )
        if res.stopped:
            con.print(f"the run {res.stopped}", markup=False)
        elif res.periodic:
            closed = "on a periodic orbit" if res.closure < 1e-6 else "not on a periodic orbit"
            con.print(
                f"orbit closure over the window: {res.closure:.3g} (relative max |s(end) - "
                f"s(start)|): the run is {closed}"
                + ("" if res.closure < 1e-6 else "; rho is the growth of perturbations along it"),
                markup=False,
            )
        con.print(
            f"verdict: {res.verdict}: spectral radius {rho} "
            + ("< 1: locally exponentially stable" if res.stable else ">= 1 or diverged")
            + " at this dt (held torque, discretised observer, integrator as configured; "
            "sensor without noise and quantization)",
            markup=False,
        )
        m = out.get("max_dt")
        if m is not None:
            con.print(
                f"largest dt with rho < 1: {_s(m['dt_stable'])} (rho >= 1 or diverged at "
                f"{_s(m['dt_unstable'])}; bisected to {m['rel']:.0%}, {m['checks']} checks)",
                markup=False,
            )
            if m.get("work_limit"):
                con.print(f"the dt search {m['work_limit']}", markup=False)
        b = out.get("roa_dt_boundary")
        if b is not None:
            if b["dt_converges"] is None:
                text = b.get("note", "no converging dt")
            else:
                why = "" if b["fails_as"] is None else f" ({b['fails_as'][0]})"
                text = f"converges at {_s(b['dt_converges'])}, not at {_s(b['dt_fails'])}{why}"
            con.print(
                f"roa's empirical dt boundary (max |e|, |qt| <= {roa_tol:g} over the last 20%): "
                + text,
                markup=False,
            )
        raise typer.Exit(0 if res.stable else 1)
