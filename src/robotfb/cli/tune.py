"""``robotfb tune``: Optuna search of gains (or any keys) for one or two objectives."""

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
    scenario_command,
)
from robotfb.cli.outputs import check_apart, check_plot, read_paths
from robotfb.cli.sweep import exit_interrupted, interruptible, progress_bar


@scenario_command()
def tune(
    scenario: Scenario,
    vary: Annotated[
        list[str] | None,
        typer.Option(
            "--vary", help="KEY=LO:HI, KEY=LO:HI:log or KEY=v1,v2,... to search (repeat)."
        ),
    ] = None,
    trials: Annotated[int, typer.Option("--trials", help="Trials to add in this call.")] = 50,
    objective: Annotated[
        list[str] | None,
        typer.Option(
            "--objective",
            help="Metric to minimise (repeat for two: a Pareto front). Aliases: tracking "
            "(rms_abs_e_rest), peak-torque (max_abs_tau), torque-variation (tau_tv_per_s). "
            "Default tracking.",
        ),
    ] = None,
    storage: Annotated[
        str, typer.Option("--storage", help="Optuna storage URL; a second call continues it.")
    ] = "sqlite:///study.db",
    study: Annotated[str, typer.Option("--study", help="Study name in the storage.")] = "robotfb",
    sampler_seed: Annotated[
        int,
        typer.Option(
            "--sampler-seed",
            min=0,
            max=2**32 - 1,
            help="Seed of the TPE sampler (--seed is the sensor noise seed).",
        ),
    ] = 0,
    transient: Annotated[
        float, typer.Option("--transient", help="End of the transient for 'tracking', s.")
    ] = 10.0,
    require_check_gains: Annotated[
        bool,
        typer.Option("--require-check-gains", help="Trials must pass check-gains (constraint)."),
    ] = False,
    check_samples: Annotated[
        int,
        typer.Option(
            "--check-samples", min=1, max=10_000_000, help="--samples of each trial's check-gains."
        ),
    ] = 500,
    check_effort: effort_option(
        "--check-effort", "Work budget of each check (where it has one)."
    ) = None,
    json_out: JsonOpt = False,
    plot: Annotated[
        Path | None, typer.Option("--plot", help="PNG: history (and the Pareto front).")
    ] = None,
) -> None:
    """Tune gains with Optuna's TPE; prints the best as a [gains] table to paste."""
    with _user_errors():
        from robotfb.cli.flags import echo_json, only_with

        only_with("--require-check-gains", require_check_gains, "check_samples", "check_effort")
        from robotfb.explore import tune as tn
        from robotfb.report import fmt, to_json

        if plot is not None:
            check_plot(plot, (".png",))
        data, source = scenario.data()
        inputs = read_paths(data, scenario.config)
        if storage.startswith("sqlite:///"):  # the study's database (and its lock file)
            db = Path(storage[len("sqlite:///") :])
            inputs += [db, db.with_name(db.name + ".lock")]
        check_apart({"--plot": plot}, inputs)
        with interruptible() as stop, progress_bar("tune", json_out, "trials") as prog:
            res = tn.tune(
                data,
                list(vary or []),
                trials=trials,
                objectives=list(objective or ["tracking"]),
                storage=storage,
                study=study,
                seed=sampler_seed,
                transient=transient,
                require_check_gains=require_check_gains,
                check_samples=check_samples,
                check_effort=check_effort,
                source=source,
                stop=stop,
                progress=prog,
            )
        from optuna.trial import TrialState

        all_trials = res.study.get_trials(deepcopy=False)
        n_fail = sum(t.state == TrialState.FAIL for t in all_trials)
        n_done = sum(t.state == TrialState.COMPLETE for t in all_trials)
        best = res.best()
        toml = tn.gains_toml(res, best[0]) if best else None
        written = []
        if plot is not None:
            from robotfb.explore.plots import plot_tune

            written.append(str(plot_tune(res, plot)))
        keys = [v.key for v in res.varies]
        if json_out:
            echo_json(
                to_json(
                    {
                        "study": study,
                        "storage": storage,
                        "objectives": res.metrics,
                        "trials": len(all_trials),
                        "new": res.new,
                        "completed": n_done,
                        "failed": n_fail,
                        "feasible": len(res.feasible()),
                        "best": [
                            {"number": t.number, "values": t.values, "params": t.params}
                            for t in best
                        ],
                        "gains_toml": toml,
                        "files": written,
                    }
                )
            )
            _interrupted(res.new, trials, storage)
            return
        from rich.table import Table

        con = _console()
        con.print(
            f"study {study!r} in {storage}: {len(all_trials)} trials ({res.new} new), "
            f"{n_done} completed, {n_fail} failed (stopped or refused)"
            + (f", {len(res.feasible())} pass check-gains" if require_check_gains else "")
        )
        from robotfb.view.labels import label

        title = "Best trial" if len(res.metrics) == 1 else "Pareto front"
        shown = _spread(best, FRONT_ROWS)
        more = (
            f"; {len(shown)} of {len(best)} points shown, evenly along the front (--json lists all)"
            if len(shown) < len(best)
            else (f"; all {len(best)} points" if len(best) > 1 else "")
        )
        tab = Table(title=f"{title} ({', '.join(res.metrics)}, minimised{more})")
        for c in ["trial", *keys, *res.metrics]:
            tab.add_column(label(c, transient=transient) if c != "trial" else c, justify="right")
        for t in shown:
            tab.add_row(str(t.number), *(fmt(t.params[k]) for k in keys), *map(fmt, t.values))
        if best:
            con.print(tab)
        if toml:
            label = "best" if len(res.metrics) == 1 else f"best {res.metrics[0]} on the front"
            con.print(f"# {label} (trial {best[0].number}):")
            con.print(toml, markup=False, highlight=False)
        else:
            con.print("no feasible completed trial yet")
        for f in written:
            con.print(f"wrote {f}")
        _interrupted(res.new, trials, storage)


def _interrupted(new: int, trials: int, storage: str) -> None:
    """Exit 130 after Ctrl-C (fewer trials than asked), saying what was kept."""
    if new < trials:
        msg = f"interrupted after {new} of {trials} trials (kept in {storage})"
        _console(stderr=True).print(msg, markup=False)
        exit_interrupted()


#: rows of the Pareto-front table at most (the table's title says how many of how many)
FRONT_ROWS = 20


def _spread(items: list, n: int) -> list:
    """``items`` when there are at most ``n``, else ``n`` of them evenly spaced from the first
    to the last (both ends of a front)."""
    if len(items) <= n:
        return list(items)
    idx = sorted({round(i * (len(items) - 1) / (n - 1)) for i in range(n)})
    return [items[i] for i in idx]
