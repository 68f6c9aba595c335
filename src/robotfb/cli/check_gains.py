"""``robotfb check-gains``: Theorem 1's sufficient conditions for a configuration."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Annotated, Any

import typer

from robotfb.cli.common import (
    JsonOpt,
    Scenario,
    _console,
    _user_errors,
    effort_option,
    not_nan,
    positive,
    sample_seed_option,
    scenario_command,
)
from robotfb.errors import RobotfbError

#: alpha values tried by ``--suggest --search-alpha``, 1/s
ALPHAS = (0.5, 1.0, 2.0)


@scenario_command("check-gains", config_argument=True)
def check_gains_cmd(
    scenario: Scenario,
    radius: Annotated[
        float | None,
        typer.Option(
            "--radius",
            callback=positive(),
            help="Region radius R (default: from (53)-(54)).",
        ),
    ] = None,
    kn: Annotated[
        float | None,
        typer.Option(
            "--kn",
            callback=positive(finite=True),
            help="Fix the damping constant kn of (58).",
        ),
    ] = None,
    sigma_floor: Annotated[
        float | None,
        typer.Option(
            "--sigma-floor",
            callback=positive(finite=True),
            help="Assumption 1's floor on sigma_min(J), m/rad (default: min at q(0), on the path).",
        ),
    ] = None,
    sensitivity: Annotated[
        bool,
        typer.Option(
            "--sensitivity/--no-sensitivity", help="Bracket rho_c at twice and half the floor."
        ),
    ] = True,
    effort: effort_option("--effort", "Scale of the branch-and-bound box budgets.") = 1.0,
    tol: Annotated[
        float | None,
        typer.Option(
            "--tol",
            callback=positive(finite=True),
            help="Relative tolerance of the brackets (default: 2e-3 / effort for rho_c, "
            "1e-2 / effort for rho_o).",
        ),
    ] = None,
    samples: Annotated[
        int,
        typer.Option(
            "--samples",
            min=1,
            max=10_000_000,
            help="Random states (robots without certified bounds).",
        ),
    ] = 2000,
    sample_seed: sample_seed_option("the sampled states") = 0,
    suggest: Annotated[
        bool,
        typer.Option("--suggest", help="Search the smallest gains that PASS the certified check."),
    ] = False,
    search_alpha: Annotated[
        bool,
        typer.Option(
            "--search-alpha",
            help="With --suggest: also try alpha = 0.5, 1, 2 (three times slower).",
        ),
    ] = False,
    margin: Annotated[
        float,
        typer.Option(
            "--margin",
            min=0,
            max=10,
            callback=not_nan,
            help="With --suggest: relative margin on every condition.",
        ),
    ] = 0.1,
    json_out: JsonOpt = False,
) -> None:
    """Check gains against Theorem 1's sufficient conditions (48), (51), (52), alpha > 1/(2 kn).

    Exit code 0 PASS (every condition holds with certified upper bounds), 1 FAIL (a condition
    fails with certified lower bounds), 3 INCONCLUSIVE or NOT APPLICABLE, 2 invalid input.
    """
    with _user_errors():
        from robotfb.cli.flags import echo_json, only_with

        only_with("--suggest", suggest, "search_alpha", "margin")
        import warnings

        import numpy as np

        from robotfb.report import to_json
        from robotfb.sim.build import build
        from robotfb.theorem.conditions import check_gains
        from robotfb.theorem.suggest import suggest_gains

        cfg, source = scenario.load()
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore", RuntimeWarning)  # e.g. Ko2 = alpha (Ko1 - alpha)
            setup = build(cfg, source)  # overflowing for alpha = 1e300: refused below
        with _progress(not json_out) as progress:
            try:
                result = check_gains(
                    setup,
                    samples=samples,
                    seed=sample_seed,
                    radius=radius,
                    kn=kn,
                    sigma_floor=sigma_floor,
                    effort=effort,
                    sensitivity=sensitivity,
                    progress=progress,
                    tol=tol,
                )
                sug = None
                if suggest:
                    sug = suggest_gains(
                        setup,
                        alphas=ALPHAS if search_alpha else None,
                        margin=margin,
                        radius=radius,
                        sigma_floor=sigma_floor,
                        effort=effort,
                        samples=samples,
                        seed=sample_seed,
                        progress=progress,
                    )
            except (ValueError, ZeroDivisionError, OverflowError, FloatingPointError) as exc:
                if radius is not None and isinstance(exc, OverflowError | FloatingPointError):
                    raise RobotfbError(
                        f"--radius {radius:g}: too large, the bounds overflow at this radius "
                        f"({type(exc).__name__}: {exc})"
                    ) from None
                raise RobotfbError(f"{source or 'configuration'}: check-gains: {exc}") from None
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
            echo_json(to_json(out))
        else:
            con = _console()
            for table in tables(result):
                con.print(table)
            con.print(verdict_line(result), markup=False)
            if sug is not None:
                con.print(f"suggestion: {sug.note}", markup=False)
                con.print(sug.toml(), markup=False)
        raise typer.Exit(result.exit_code)


@contextmanager
def _progress(show: bool) -> Iterator[Any]:
    """A rich progress bar on stderr (a terminal only), one task per bracketed quantity."""
    con = _console(stderr=True)
    if not show or not con.is_terminal:
        yield None
        return
    from rich.progress import Progress

    with Progress(console=con, transient=True) as bar:
        tasks: dict[str, Any] = {}

        def update(label: str, done: int, total: int) -> None:
            if label not in tasks:
                tasks[label] = bar.add_task(f"bracketing {label}", total=total)
            bar.update(tasks[label], completed=done, total=total)

        yield update


def verdict_line(c: Any) -> str:
    """One line: the verdict and why."""
    text = {
        "pass": "PASS: every condition holds with the certified upper bounds, on the region "
        "||z|| <= R with sigma_min(J) >= the floor, which is certified forward invariant for "
        "this start (sqrt(2 V(0)) <= R'); this covers the idealised loop of Theorem 1 "
        "(continuous time, exact model, no torque limit); the sampled loop that runs (held "
        "torque, discretised observer) at the configured dt is checked by `robotfb "
        "stability` (docs/stability.md)",
        "fail": "FAIL: a condition fails already with the "
        + ("certified " if c.method == "certified" else "sampled ")
        + "lower bounds (witness states below); the conditions are sufficient, not "
        "necessary: simulate to see whether the gains still converge",
        "inconclusive": "INCONCLUSIVE: the brackets straddle a condition"
        if c.gap or not all(r.holds for r in c.conditions)
        else "INCONCLUSIVE: every condition holds with the certified upper bounds, but the "
        "certificate is not supported",
        "not applicable": "NOT APPLICABLE",
    }[c.verdict]
    if c.gap:
        text += "; open: " + "; ".join(c.gap)
    if c.reasons:
        text += " (" + "; ".join(c.reasons) + ")"
    return f"verdict: {text}"


def tables(c: Any) -> list[Any]:
    """Rich tables of a :class:`~robotfb.theorem.conditions.GainCheck`."""
    from rich.table import Table
    from rich.text import Text

    from robotfb.report import fmt

    if not c.bounds and not c.conditions:  # NOT APPLICABLE before any bound: the line says why
        return []

    bt = Table(title=f"Bounds ({c.method})", header_style="bold")
    for col in ("quantity", "lower", "upper", "how"):
        bt.add_column(col, justify="right" if col in ("lower", "upper") else "left")
    for name, b in c.bounds.items():
        bt.add_row(Text(name), Text(fmt(b.lo)), Text(fmt(b.hi)), Text(b.how))
    for k, v in c.region.items():
        bt.add_row(Text(k), Text(fmt(v)), Text(""), Text("region"))
    bt.add_row(Text("kn"), Text(fmt(c.kn)), Text(""), Text(c.kn_source))
    iv = "none" if c.kn_interval is None else fmt(list(c.kn_interval))
    bt.add_row(
        Text("kn interval"), Text(iv), Text(""), Text("certified: (51), (52), alpha > 1/(2 kn)")
    )
    out = [bt]
    if c.conditions:
        ct = Table(title="Conditions of Theorem 1", header_style="bold")
        for col in ("condition", "left side", "right side [lower, upper]", "status"):
            ct.add_column(col, justify="left" if col in ("condition", "status") else "right")
        colour = {"holds": "green", "fails": "red", "undecided": "yellow"}
        for r in c.conditions:
            ct.add_row(
                Text(f"{r.name}: {r.equation}"),
                Text(fmt(r.lhs)),
                Text(fmt([r.rhs_lo, r.rhs_hi])),
                Text(r.status, colour[r.status]),
            )
        out.append(ct)
    if c.witnesses:
        wt = Table(title="Witness states (attain the lower bounds)", header_style="bold")
        for col in ("bound", "certified value", "t, q, r, qt, s"):
            wt.add_column(col)
        for k, w in c.witnesses.items():
            st = w.get("state")
            val = w.get("certified_value")
            txt = (
                "none found" if st is None else ", ".join(f"{n} = {fmt(v)}" for n, v in st.items())
            )
            wt.add_row(Text(k), Text("" if val is None else fmt(val)), Text(txt))
        out.append(wt)
    if c.sensitivity:
        stt = Table(title="Sensitivity to the sigma floor (Assumption 1)", header_style="bold")
        for col in ("sigma floor", "rho_c", "Kc needed above", "contains q(0)"):
            stt.add_column(col)
        for r in c.sensitivity:
            stt.add_row(
                Text(fmt(r["sigma_floor"])),
                Text(fmt(r["rho_c"])),
                Text(fmt(r["Kc_needed_above"])),
                Text(str(r["contains_q0"])),
            )
        out.append(stt)
    return out
