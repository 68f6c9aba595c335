"""``robotfb sweep``: many runs over a grid or sample of configuration keys, one row each."""

from __future__ import annotations

import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any

import typer

from robotfb.cli.common import (
    JsonOpt,
    Scenario,
    _console,
    _user_errors,
    jobs_limit,
    positive,
    sample_seed_option,
    scenario_command,
)
from robotfb.cli.outputs import check_apart, check_output, check_plot, read_paths
from robotfb.errors import RobotfbError

VaryOpt = Annotated[
    list[str] | None,
    typer.Option(
        "--vary",
        help="KEY=SPEC: a dotted configuration key (gains.Kc, simulation.dt, initial.q0[1], ...) "
        "and a:b:n, a:b:n:log, a:b[:log] (random/sobol) or v1,v2,... (repeat).",
    ),
]
ClusterOpt = Annotated[
    str | None,
    typer.Option(
        "--cluster",
        help="Run on Dask distributed: 'local' starts a LocalCluster, else a scheduler ADDRESS "
        "(tcp://host:8786). Default: local worker processes.",
    ),
]
JobsOpt = Annotated[
    int | None,
    typer.Option(
        "--jobs",
        "-j",
        min=1,
        callback=jobs_limit,
        help="Local worker processes (1: this process; at most 4 per CPU). Default: cores.",
    ),
]
SampleSeedOpt = sample_seed_option("the random/sobol points")


class Stop:
    """The Ctrl-C flag the runners poll (call it); inside :meth:`hard` a Ctrl-C raises
    KeyboardInterrupt at once instead (code that cannot poll: a theorem check), and so does a
    Ctrl-C before the first poll (the preparation: building the base run, opening a study;
    nothing is done yet to keep, :func:`interruptible` exits 130)."""

    def __init__(self) -> None:
        self.flag = False
        self._hard = 0
        self.polled = False

    def __call__(self) -> bool:
        self.polled = True
        return self.flag

    @contextmanager
    def hard(self) -> Iterator[None]:
        """Ctrl-C raises KeyboardInterrupt inside (after setting the flag)."""
        if self.flag:
            raise KeyboardInterrupt
        self._hard += 1
        try:
            yield
        finally:
            self._hard -= 1

    def handler(self, signum: int, frame: Any) -> None:
        """The SIGINT handler: set the flag; raise on a second Ctrl-C or inside :meth:`hard`."""
        first = not self.flag
        self.flag = True
        if not first or self._hard or not self.polled:
            raise KeyboardInterrupt


def exit_interrupted() -> None:
    """Exit with 130 at once: the objects left are frozen out of the collector first, so that
    the interpreter's last garbage collection (seconds, with the compiled code loaded) does not
    delay the exit after Ctrl-C."""
    import gc

    gc.freeze()
    raise typer.Exit(130)


@contextmanager
def interruptible() -> Iterator[Stop]:
    """Ctrl-C sets a flag (polled by the runners) instead of raising; a second one raises."""
    stop = Stop()
    if threading.current_thread() is not threading.main_thread():
        yield stop
        return
    old = signal.signal(signal.SIGINT, stop.handler)
    try:
        yield stop
    except KeyboardInterrupt:
        if stop.polled:
            raise
        signal.signal(signal.SIGINT, old)
        typer.echo("interrupted while preparing: nothing was run", err=True)
        exit_interrupted()
    finally:
        signal.signal(signal.SIGINT, old)


#: what a worker process that died is seen as (its plugin's ``os._exit``, the OOM killer):
#: the process pool's and Dask's names for it
_DEAD_WORKER = ("BrokenProcessPool", "KilledWorker")


@contextmanager
def _worker_died() -> Iterator[None]:
    """A sweep whose worker process died (an ``os._exit`` in a plugin, the OOM killer) is a
    run that failed (exit 1, the rows so far kept), not bad input (exit 2)."""
    try:
        yield
    except RobotfbError as exc:
        if type(exc.__cause__).__name__ in _DEAD_WORKER:
            exc.exit_code = 1  # type: ignore[attr-defined]
        raise


@contextmanager
def progress_bar(
    label: str, quiet: bool, unit: str = "runs"
) -> Iterator[Callable[[int, int], None]]:
    """``progress(done, total)`` with an ETA on stderr: a bar on a terminal, else a line at
    most every 5 s; nothing when ``quiet``."""
    err = _console(stderr=True)
    if quiet:
        yield lambda done, total: None
        return
    if err.is_terminal:
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        cols = (TextColumn(label), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
        with Progress(*cols, TextColumn("ETA"), TimeRemainingColumn(), console=err) as bar:
            task = bar.add_task(label, total=None)
            yield lambda done, total: bar.update(task, completed=done, total=total)
        return
    t0, last = time.monotonic(), [time.monotonic()]

    def line(done: int, total: int) -> None:
        now = time.monotonic()
        if now - last[0] < 5.0 or done == 0 or done >= total:
            return
        last[0] = now
        eta = (now - t0) / done * (total - done)
        print(f"{label}: {done}/{total} {unit}, ETA {eta:.0f} s", file=sys.stderr, flush=True)

    yield line


def complete_method(incomplete: str) -> list[str]:
    """Shell completion of ``--method``."""
    from robotfb.explore.spec import METHODS

    return [m for m in METHODS if m.startswith(incomplete)]


@scenario_command()
def sweep(
    scenario: Scenario,
    vary: VaryOpt = None,
    out: Annotated[
        Path | None, typer.Option("--out", help="Rows file, .csv (appended) or .parquet.")
    ] = None,
    method: Annotated[
        str,
        typer.Option(
            "--method",
            help="grid (product of a:b:n), random or sobol.",
            autocompletion=complete_method,
        ),
    ] = "grid",
    samples: Annotated[
        int | None, typer.Option("--samples", help="Points for --method random|sobol.")
    ] = None,
    sample_seed: SampleSeedOpt = 0,
    seeds: Annotated[
        int,
        typer.Option("--seeds", help="Noise seeds per point: seed, seed+1, ... of [sensing] seed."),
    ] = 1,
    resume: Annotated[
        bool, typer.Option("--resume", help="Continue --out: skip the runs it holds.")
    ] = False,
    cluster: ClusterOpt = None,
    jobs: JobsOpt = None,
    metric: Annotated[
        str, typer.Option("--metric", help="Metric ranking the best runs (and --plot).")
    ] = "rms_abs_e_tail",
    top: Annotated[int, typer.Option("--top", min=1, help="Best runs shown.")] = 5,
    transient: Annotated[
        float,
        typer.Option(
            "--transient",
            callback=positive(finite=True),
            help="End of the transient for *_rest metrics, s.",
        ),
    ] = 10.0,
    json_out: JsonOpt = False,
    plot: Annotated[
        Path | None,
        typer.Option("--plot", help="PNG: a curve (one key) or heatmap (two keys) of --metric."),
    ] = None,
) -> None:
    """Sweep configuration keys: one run per point and seed, one row per run in --out."""
    with _user_errors():
        from robotfb.cli.flags import echo_json, only_with

        only_with("--method random or sobol", method != "grid", "sample_seed")
        from robotfb.explore import runner
        from robotfb.explore import sweep as sw
        from robotfb.report import to_json

        if out is None:
            raise RobotfbError("--out FILE.csv|FILE.parquet is required")
        check_output(out, "--out", (".csv", ".parquet"))
        if plot is not None:
            check_plot(plot, (".png",))
        names = runner.metric_names()
        if metric not in names:
            raise RobotfbError(f"--metric {metric!r} is not a metric; one of: {', '.join(names)}")
        vary = list(vary or [])
        if plot is not None and len(vary) not in (1, 2):
            raise RobotfbError("--plot needs one or two --vary keys")
        data, source = scenario.data()
        check_apart({"--out": out, "--plot": plot}, read_paths(data, scenario.config))
        import rich.table  # noqa: F401 - now, not after a Ctrl-C (the summary needs it)

        p = sw.plan(
            data, vary, method=method, samples=samples, seed=sample_seed, seeds=seeds, source=source
        )
        check_window(p, metric, transient)
        with interruptible() as stop, progress_bar("sweep", json_out) as prog, _worker_died():
            res = sw.run(
                p,
                out,
                resume=resume,
                cluster=cluster,
                jobs=jobs,
                transient=transient,
                stop=stop,
                progress=prog,
                metric=metric,
                top=top,
            )
        keys = [v.key for v in p.varies]
        written = []
        if plot is not None:
            from robotfb.explore.plots import plot_sweep

            logs = [v.key for v in p.varies if v.log]
            grid = p.method == "grid"
            written.append(str(plot_sweep(res.rows, keys, metric, plot, log_keys=logs,
                                          grid=grid, transient=transient)))  # fmt: skip
        counts = res.tally.counts
        best = res.tally.best
        if json_out:
            echo_json(
                to_json(
                    {
                        "out": str(out),
                        "runs": p.total,
                        "rows": res.tally.n,
                        "new": res.new,
                        "skipped": res.skipped,
                        "finished": res.finished,
                        "counts": counts,
                        "metric": metric,
                        "metric_window": window_note(best, metric, transient).strip(" ()"),
                        "best": best,
                        "varied": keys,
                        "files": written,
                    }
                )
            )
        else:
            _print_summary(p, res, counts, best, metric, out, written, transient)
        if not res.finished:
            _console(stderr=True).print(
                f"interrupted: {res.tally.n} of {p.total} runs in {out}; "
                "run again with --resume to finish"
            )
            exit_interrupted()


def check_window(p: Any, metric: str, transient: float) -> None:
    """Refuse ranking by a metric of the window after ``--transient`` when no run reaches it
    (every value NaN: the "best" runs would be an arbitrary pick).

    Raises
    ------
    RobotfbError
        ``"--transient T s must be below the duration ..."``.
    """
    if metric != "rms_abs_e_rest" or any(v.key == "simulation.duration" for v in p.varies):
        return
    setup = p.base.setup
    duration = setup.config.simulation.duration if setup is not None else None
    if duration is not None and transient >= duration:
        raise RobotfbError(
            f"--transient {transient:g} s must be below the duration ({duration:g} s) for "
            f"--metric {metric} (the tracking error after the transient)"
        )


def window_note(rows: list[dict[str, Any]], metric: str, transient: float) -> str:
    """Which window a ranking metric covers: `` (RMS |e| over the last 1.5 s of each run)``."""
    if metric == "rms_abs_e_tail":
        w = sorted({r["tail_window"] for r in rows if r.get("tail_window") == r.get("tail_window")})
        span = " or ".join(f"{x:.4g}" for x in w) or "?"
        return f" (RMS |e| over the last {span} s of each run)"
    if metric == "rms_abs_e_transient":
        return f" (RMS |e| over 0-{transient:g} s)"
    if metric == "rms_abs_e_rest":
        return f" (RMS |e| after {transient:g} s)"
    return ""


def _print_summary(
    p: Any, res: Any, counts: dict[str, int], best: list[dict[str, Any]], metric: str,
    out: Path, written: list[str], transient: float,
) -> None:  # fmt: skip
    from rich.table import Table

    from robotfb.report import fmt

    con = _console()
    con.print(
        f"{res.tally.n} of {p.total} runs in {out} ({res.new} new, {res.skipped} already "
        f"there): {counts['completed']} completed, {counts['stopped']} stopped, "
        f"{counts['refused']} refused"
        + (f", {counts['failed']} failed" if counts["failed"] else "")
    )
    keys = [v.key for v in p.varies]
    tab = Table(title=f"Best runs by {metric}{window_note(best, metric, transient)}")
    extra = [c for c in ("final_abs_e", "max_abs_tau") if c != metric]
    cols = ["run", *keys, "sensing.seed", metric, *extra]
    for c in cols:
        tab.add_column("seed" if c == "sensing.seed" else c, justify="right", overflow="fold")
    for r in best:
        tab.add_row(*(fmt(r[c]) for c in cols))
    con.print(tab)
    stopped = res.tally.not_completed  # the smallest run ids: the same however they finished
    for r in stopped:
        where = ", ".join(f"{k} = {fmt(r[k])}" for k in keys)
        when = f" at t = {r['stop_time']:.4g} s" if r["status"] == "stopped" else ""
        con.print(f"{r['status']}{when} ({where}): {r['message']}", soft_wrap=True)
    for f in written:
        con.print(f"wrote {f}")
