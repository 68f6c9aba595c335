"""``robotfb check-gains``: Theorem 1's sufficient conditions for a configuration."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from robotfb.cli.common import (
    DtOpt,
    DurOpt,
    JsonOpt,
    ObserverOpt,
    Q0Opt,
    RobotOpt,
    SetOpt,
    TrajOpt,
    _console,
    _scenario,
    _user_errors,
    app,
)
from robotfb.errors import RobotfbError


@app.command("check-gains")
def check_gains_cmd(
    config: Annotated[
        Path | None, typer.Argument(help="TOML run configuration (default: the paper's scenario).")
    ] = None,
    radius: Annotated[
        float | None, typer.Option("--radius", help="Region radius R (default: from (53)-(54)).")
    ] = None,
    kn: Annotated[
        float | None, typer.Option("--kn", help="Fix the damping constant kn of (58).")
    ] = None,
    samples: Annotated[
        int, typer.Option("--samples", help="Random states for rho_o, rho_c.")
    ] = 2000,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the sampling.")] = 0,
    suggest: Annotated[
        bool,
        typer.Option("--suggest", help="Search the smallest gains that satisfy all conditions."),
    ] = False,
    search_alpha: Annotated[
        bool, typer.Option("--search-alpha", help="With --suggest: search alpha too.")
    ] = False,
    margin: Annotated[
        float, typer.Option("--margin", help="With --suggest: relative margin on every condition.")
    ] = 0.1,
    robot: RobotOpt = None,
    observer: ObserverOpt = None,
    trajectory: TrajOpt = None,
    dt: DtOpt = None,
    duration: DurOpt = None,
    q0: Q0Opt = None,
    sets: SetOpt = None,
    json_out: JsonOpt = False,
) -> None:
    """Check gains against Theorem 1's sufficient conditions (48), (51), (52), alpha > 1/(2 kn).

    Exit code 0 when every condition holds, 1 when any fails, 2 for an invalid configuration.
    """
    with _user_errors():
        from robotfb.analysis.conditions import check_gains, suggest_gains
        from robotfb.report import gain_check_tables, to_json
        from robotfb.sim.build import build

        if samples < 1:
            raise RobotfbError(f"--samples must be >= 1 (got {samples})")
        if radius is not None and radius <= 0:
            raise RobotfbError(f"--radius must be > 0 (got {radius})")
        if kn is not None and kn <= 0:
            raise RobotfbError(f"--kn must be > 0 (got {kn})")
        if margin < 0:
            raise RobotfbError(f"--margin must be >= 0 (got {margin})")
        cfg, source = _scenario(
            config,
            robot,
            observer,
            trajectory,
            dt,
            duration,
            None,
            None,
            None,
            None,
            None,
            sets,
            q0,
        )
        setup = build(cfg, source)
        from robotfb.cli.progress import bar

        try:
            with bar("checking the conditions", None, not json_out) as update:
                result = check_gains(setup, samples=samples, seed=seed, radius=radius, kn=kn)
                sug = None
                if suggest:
                    update(0, "searching gains (--suggest; about a minute)")
                    sug = suggest_gains(
                        setup,
                        margin=margin,
                        search_alpha=search_alpha,
                        samples=samples,
                        seed=seed,
                        radius=radius,
                    )
        except ValueError as exc:
            raise RobotfbError(f"{source or 'configuration'}: {exc}") from None
        if json_out:
            out = result.as_dict()
            if sug is not None:
                out["suggestion"] = {
                    "found": sug.found,
                    "note": sug.note,
                    "gains": sug.gains,
                    "toml": sug.toml(),
                    "check": sug.check.as_dict(),
                }
            typer.echo(to_json(out))
        else:
            con = _console()
            for table in gain_check_tables(result):
                con.print(table)
            verdict = (
                "every condition holds"
                if result.holds
                else (
                    "some conditions FAIL (they are sufficient, not necessary: "
                    "simulate to see whether the gains still converge)"
                )
            )
            con.print(f"verdict: {verdict}", markup=False)
            if sug is not None:
                con.print(f"suggestion: {sug.note}", markup=False)
                con.print(sug.toml(), markup=False)
        raise typer.Exit(0 if result.holds else 1)
