"""The ``robotfb`` command line: thin Typer commands over the library's plain functions.

One module per command (``simulate``, ``check_gains``, ``compare``, ``listing``); the app, the
error handler and the shared options are in :mod:`robotfb.cli.common`. Known errors print one red
line on stderr and exit with code 2; ``robotfb --debug ...`` shows the traceback instead. A run
stopped by a stop rule exits with code 1 after its results are summarised and saved.
"""

from __future__ import annotations

import sys

from robotfb.cli.common import app

# importing a command module registers its command on the app, in this order in --help
# isort: off
from robotfb.cli import simulate, check_gains, compare, listing  # noqa: F401
from robotfb.cli import sweep, tune, roa  # noqa: F401
# isort: on

__all__ = ["app", "main"]


def main() -> None:
    """Console-script entry point."""
    app()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
