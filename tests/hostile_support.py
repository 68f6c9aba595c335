"""What every hostile case checks (tests/test_hostile_*.py of round 2): the command line through
Typer's CliRunner, no Python exception escaping, no traceback, no warning shown, the expected
exit code, and for exit 2 one ``error:`` line (or click's usage error) naming what is wrong."""

from __future__ import annotations

import warnings
from dataclasses import dataclass

from typer.testing import CliRunner

from robotfb.cli import app

#: library deprecation noise is not the program warning the user
IGNORED_WARNINGS = (DeprecationWarning, PendingDeprecationWarning, ImportWarning)


@dataclass
class Outcome:
    """What a command printed and how it ended."""

    exit_code: int
    stdout: str
    stderr: str


def run(args: list[str], exit: int | None, fragment: str | None = None) -> Outcome:
    """Run ``robotfb ARGS``; assert the exit code (None: 0, 1 or 2), the ``fragment`` in stderr
    (or stdout for exit 0) and that nothing escapes: no exception, traceback, warning or
    overlong line."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        r = CliRunner().invoke(app, [str(a) for a in args])
    out, err = r.stdout, r.stderr
    brief = f"exit {r.exit_code}\nstdout: {out[-1500:]}\nstderr: {err[-1500:]}"
    assert r.exception is None or isinstance(r.exception, SystemExit), (
        f"{type(r.exception).__name__}: {r.exception}\n{brief}"
    )
    assert "Traceback" not in out + err, brief
    assert r.exit_code == exit if exit is not None else r.exit_code in (0, 1, 2), brief
    if r.exit_code == 2:
        assert err.startswith("error:") or "Usage:" in err, brief
        assert "Aborted" not in err, brief
    assert all(len(line) <= 500 for line in err.splitlines()), brief
    if fragment is not None:
        assert fragment in (err if r.exit_code else out + err), brief
    shown = [w for w in caught if not issubclass(w.category, IGNORED_WARNINGS)]
    assert not shown, [f"{w.category.__name__}: {w.message}" for w in shown]
    return Outcome(r.exit_code, out, err)
