"""Find example-robot-data's URDFs without a loader package.

example-robot-data 6.x installs its files under ``cmeel.prefix/share/example-robot-data/robots``
inside a ``site-packages`` directory; this module looks for that folder on ``sys.path``.
"""

from __future__ import annotations

import sys
from functools import cache
from pathlib import Path

SUBDIR = Path("cmeel.prefix") / "share" / "example-robot-data" / "robots"


@cache
def robots_dir() -> Path:
    """The ``robots`` folder of example-robot-data.

    Raises
    ------
    FileNotFoundError
        When example-robot-data is not installed.
    """
    for entry in sys.path:
        candidate = Path(entry) / SUBDIR
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(
        "example-robot-data not found: no cmeel.prefix/share/example-robot-data/robots on "
        "sys.path (pip install example-robot-data)"
    )


def urdf(relative: str) -> str:
    """Absolute path of a URDF inside example-robot-data's ``robots`` folder."""
    path = robots_dir() / relative
    if not path.is_file():
        raise FileNotFoundError(f"example-robot-data has no {relative}")
    return str(path)
