"""``robotfb roa``: an empirical region of attraction and the sample-period boundary."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from robotfb.cli.common import (
    JsonOpt,
    Scenario,
    _console,
    _user_errors,
    effort_option,
    sample_seed_option,
    scenario_command,
)
from robotfb.cli.outputs import check_apart, check_plot, read_paths
from robotfb.cli.sweep import exit_interrupted, interruptible, progress_bar


@scenario_command()
def roa(
    scenario: Scenario,
    samples: Annotated[int, typer.Option("--samples", help="Sampled initial errors.")] = 200,
    vary_initial: Annotated[
        list[str] | None,
        typer.Option(
            "--vary-initial",
            help="q0, qh0 or dqh0, optionally =HALF-WIDTH (rad, rad, rad/s; defaults 0.3, 1, 5) "
            "(repeat). Default qh0: the observation error qt(0).",
        ),
    ] = None,
    sample_seed: sample_seed_option("the sampled initial errors") = 0,
    tol: Annotated[
        float, typer.Option("--tol", help="Converged: max |e|, |qt| over the tail <= tol.")
    ] = 1e-3,
    tail: Annotated[
        float, typer.Option("--tail", help="Fraction of the run at its end for --tol.")
    ] = 0.2,
    theorem_samples: Annotated[
        int,
        typer.Option(
            "--theorem-samples",
            min=0,
            max=10_000_000,
            help="check-gains --samples for R (0: skip).",
        ),
    ] = 500,
    theorem_effort: effort_option(
        "--theorem-effort", "check-gains' work budget (where it has one)."
    ) = None,
    dt_boundary: Annotated[
        bool,
        typer.Option("--dt-boundary/--no-dt-boundary", help="Bisect the largest converging dt."),
    ] = True,
    json_out: JsonOpt = False,
    plot: Annotated[
        Path | None, typer.Option("--plot", help="PNG: the map of outcomes and radii.")
    ] = None,
) -> None:
    """Empirical region of attraction next to Theorem 1's R, and the largest converging dt."""
    with _user_errors():
        from robotfb.cli.flags import echo_json, only_with

        only_with("--theorem-samples N > 0", theorem_samples > 0, "theorem_effort")
        from robotfb.explore import roa as ra
        from robotfb.report import to_json

        if plot is not None:
            check_plot(plot, (".png",))
        data, source = scenario.data()
        check_apart({"--plot": plot}, read_paths(data, scenario.config))
        with interruptible() as stop, progress_bar("roa", json_out, "samples") as prog:
            reg = ra.region(
                data,
                list(vary_initial or []),
                samples=samples,
                seed=sample_seed,
                tol=tol,
                tail=tail,
                theorem_samples=theorem_samples,
                theorem_effort=theorem_effort,
                dt_boundary=dt_boundary,
                source=source,
                progress=prog,
                stop=stop,
            )
        written = []
        if plot is not None:
            from robotfb.explore.plots import plot_roa

            written.append(str(plot_roa(reg, plot)))
        d = reg.as_dict()
        if json_out:
            d["files"] = written
            echo_json(to_json(d))
            _interrupted(reg, samples)
            return
        con = _console()
        c = d["counts"]
        keys = ", ".join(f"{k} +- {w:g} {ra.UNITS[k]}" for k, w in reg.keys)
        con.print(
            f"{d['samples']} initial errors ({keys}; seed {sample_seed}): "
            f"{c['converged']} converged "
            f"(max |e|, |qt| <= {tol:g} over the last {tail:.0%}), {c['bounded']} bounded "
            f"but not converged, {c['stopped']} stopped, {c['refused']} refused"
            + (f", {c['failed']} failed" if c.get("failed") else "")
        )
        failure = reg.first_failure()
        if failure is not None:
            _console(stderr=True).print(f"failed: {failure}", markup=False)
        r_ok, r_fail = d["empirical_radius"], d["first_not_converged_z0_norm"]
        con.print(f"||z(0)|| of the configured start: {d['base_z0_norm']:.4g}")
        if r_fail is None:
            con.print(f"empirical radius: every sample converged (largest ||z(0)|| {r_ok:.4g})")
        else:
            con.print(
                f"empirical radius: every sample with ||z(0)|| <= {r_ok:.4g} converged "
                f"(the next, at {r_fail:.4g}, did not)"
            )
        if reg.theorem_radius is not None:
            lo, hi = reg.theorem_radius, reg.theorem_radius_hi
            shown = (
                f"{lo:.4g}"
                if hi is not None and hi <= lo * (1 + 1e-6)
                else (f"in [{lo:.4g}, {hi:.4g}]" if hi is not None else f">= {lo:.4g}")
            )
            con.print(
                f"theorem: R {'= ' if shown[0].isdigit() else ''}{shown} of (53)-(54) "
                f"(check-gains verdict for these gains: {reg.theorem_verdict})"
            )
        dt = d["dt_boundary"]
        if dt is not None:
            if dt["dt_converges"] is None:
                con.print(f"dt boundary: {dt['note']} ({dt['fails_as'][0]})")
            elif dt["dt_fails"] is None:
                con.print(
                    f"dt boundary: converges up to dt = {dt['dt_converges']:.4g} s "
                    "(a tenth of the run; no failure found)"
                )
            else:
                why = dt["fails_as"][0] + (f": {dt['fails_as'][1]}" if dt["fails_as"][1] else "")
                con.print(
                    f"dt boundary: converges at dt = {dt['dt_converges']:.4g} s (max Ko1 dt = "
                    f"{dt['Ko1_dt']:.3g}), not at {dt['dt_fails']:.4g} s ({why}); "
                    f"{dt['runs']} runs",
                    soft_wrap=True,
                )
        for f in written:
            con.print(f"wrote {f}")
        _interrupted(reg, samples)


def _interrupted(reg: object, samples: int) -> None:
    """Exit 130 after Ctrl-C, saying what was kept."""
    if getattr(reg, "interrupted", False):
        _console(stderr=True).print(
            f"interrupted: {len(reg.status)} of {samples} samples classified (shown above); "  # type: ignore[attr-defined]
            "the theorem check and the dt boundary are skipped"
        )
        exit_interrupted()
