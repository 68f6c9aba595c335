"""The ``robotfb`` command line: thin Typer commands over the library's plain functions.

One module per command (``simulate``, ``check_gains``, ``compare``, ``listing``); the app, the
error handler and the shared options are in :mod:`robotfb.cli.common`. Known errors print one red
line on stderr and exit with code 2; ``robotfb --debug ...`` shows the traceback instead. A run
stopped by a stop rule exits with code 1 after its results are summarised and saved.
"""

from __future__ import annotations

import os
import signal
import sys
from typing import Any


def _interrupted(signum: int, frame: object) -> None:
    """Ctrl-C outside the commands' own handling (while the program starts, or in a command
    that has nothing to keep): exit 130 at once, without a traceback (the objects left are
    frozen out of the last garbage collection, as in :func:`robotfb.cli.sweep.exit_interrupted`)."""
    import gc

    gc.freeze()
    raise SystemExit(130)


# the console script only (not a test or a program that imports the CLI): a Ctrl-C during the
# imports below (a second or more) must not print a KeyboardInterrupt traceback
_MAIN_PID = os.getpid()


def _terminated(signum: int, frame: Any) -> None:
    """SIGTERM (``kill PID``, a scheduler ending the job) is a Ctrl-C: the command's own
    SIGINT handling runs (what is done is kept, exit 130). In a worker process (forked, the
    handler inherited) it ends the process as by default."""
    handler = signal.getsignal(signal.SIGINT)
    if os.getpid() != _MAIN_PID or handler in (signal.SIG_IGN, None):
        signal.signal(signal.SIGTERM, signal.SIG_DFL)  # a worker, or Ctrl-C ignored: ends
        os.kill(os.getpid(), signal.SIGTERM)
        return
    if callable(handler):
        handler(signal.SIGINT, frame)
    else:
        raise KeyboardInterrupt


if os.path.basename(sys.argv[0]) == "robotfb" and (
    signal.getsignal(signal.SIGINT) is signal.default_int_handler
):
    signal.signal(signal.SIGINT, _interrupted)
    if signal.getsignal(signal.SIGTERM) == signal.SIG_DFL:
        signal.signal(signal.SIGTERM, _terminated)

# Startup time: with PYTHONDONTWRITEBYTECODE=1 (set on some machines) no import would ever be
# cached, and every command would compile numpy, scipy, pydantic, typer ... from source again
# (2.7-3.1 s per command against 0.9 s). The command line writes the bytecode caches anyway,
# as numba writes its own; ROBOTFB_NO_BYTECODE=1 keeps Python's setting.
if sys.dont_write_bytecode and not os.environ.get("ROBOTFB_NO_BYTECODE"):
    sys.dont_write_bytecode = False

__all__ = ["app", "main"]


def _app() -> Any:
    """The Typer app with every command registered: importing a command module registers its
    command, in this order in ``--help``. Imported here, not at the top, so that a command
    module importing :mod:`robotfb.cli.common` makes no import circle through this package."""
    from robotfb.cli.common import app

    # isort: off
    from robotfb.cli import simulate, check_gains, compare, config_cmd, plot_cmd, listing  # noqa: F401
    from robotfb.cli import sweep, tune, roa, stability, warmup  # noqa: F401
    from robotfb.cli import animate, report  # noqa: F401

    # isort: on
    return app


def __getattr__(name: str) -> Any:
    if name == "app":
        return _app()
    raise AttributeError(f"module 'robotfb.cli' has no attribute {name!r}")


def main() -> None:
    """Console-script entry point."""
    _app()()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
