"""Progress on stderr for long commands: a bar with elapsed time and ETA, and the first-run
compilation of the fast path named as such. Nothing is shown when stderr is not a terminal."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any


def compile_pending(setup: Any) -> bool:
    """Whether running ``setup`` will likely compile the compiled loop first: it is not loaded
    in this process yet and numba's on-disk cache has no index for it (a first run on this
    machine). The cache is looked up by the driver's module and function name."""
    import os

    from robotfb.errors import ConfigError
    from robotfb.sim import driver, engine

    try:
        if not engine.compiled(setup) or engine._WARM:
            return False
    except ConfigError:  # engine = "fast" without kernels: the run itself says so
        return False
    where, pattern = Path(driver.__file__).parent, "driver.run_chunk-*.nbi"
    env = os.environ.get("NUMBA_CACHE_DIR")
    cache = Path(env) if env else where / "__pycache__"
    return not any(cache.glob(f"**/{pattern}"))


@contextmanager
def bar(
    label: str, total: float | None, enabled: bool = True
) -> Iterator[Callable[[float, str | None], None]]:
    """A transient progress bar on stderr; yields ``update(completed, label=None)``.

    ``total = None``: the amount of work is not known; the bar pulses and shows the elapsed
    time only (no ETA is made up)."""
    from robotfb.cli.common import _console

    err = _console(stderr=True)
    if not enabled or not err.is_terminal:
        yield lambda completed, label=None: None
        return
    from rich.progress import (
        BarColumn,
        Progress,
        SpinnerColumn,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    columns: list[Any] = [SpinnerColumn(), TextColumn("{task.description}"), BarColumn()]
    if total is not None:
        columns.append(TextColumn("{task.percentage:>3.0f}%"))
    columns.append(TimeElapsedColumn())
    if total is not None:
        columns += [TextColumn("eta"), TimeRemainingColumn()]
    with Progress(*columns, console=err, transient=True) as prog:
        task = prog.add_task(label, total=total)

        def update(completed: float, text: str | None = None) -> None:
            if text is not None:
                prog.update(task, completed=completed, description=text)
            else:
                prog.update(task, completed=completed)

        yield update
