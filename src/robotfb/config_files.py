"""The files a run configuration names, resolved and carried with it: a relative robot or
model ``path`` made absolute once, at load, and a URDF robot's file text carried in the
configuration (:func:`self_contained`), so that a worker in another directory, or on another
file system, runs the same run. Used by :func:`robotfb.config.parse_config`.
"""

from __future__ import annotations

import os
from typing import Any


def robot_class(name: Any) -> Any:
    """The robot plugin class named ``name``, or None (an unknown robot, or a name that is no
    string, is reported when the run is built)."""
    if not isinstance(name, str):
        return None
    from robotfb import registry

    try:
        return registry.robots.load(name)
    except Exception:
        return None


#: the option of a robot's Options that carries its file's (path, text): robots.urdf
CARRIED = "urdf_file"


def _carries(name: Any) -> bool:
    """Whether robot plugin ``name`` takes its file's text with the configuration."""
    return CARRIED in getattr(getattr(robot_class(name), "Options", None), "model_fields", {})


def _read_text(path: str) -> str | None:
    """The UTF-8 text of the regular file ``path`` within the URDF size limit, else None (the
    build then reads the file itself and names what is wrong with it)."""
    import stat

    from robotfb.robots.validate import MAX_URDF_BYTES

    try:
        st = os.stat(path)
        if not stat.S_ISREG(st.st_mode) or st.st_size > MAX_URDF_BYTES:
            return None
        with open(path, "rb") as f:
            return f.read().decode("utf-8-sig")
    except (OSError, UnicodeDecodeError):
        return None


def self_contained(data: dict[str, Any]) -> dict[str, Any]:
    """``data`` with what its run needs from files carried inside, so that a worker in
    another directory, or on another file system, runs the same run.

    A relative ``path`` of ``[robot]`` / ``[model]`` (a configuration file's are already
    relative to its folder: :func:`robotfb.tomlfile.read_toml`) is made absolute against the
    working directory (once: at load), and a robot that takes :data:`CARRIED` (URDF robots)
    gets the file's ``(path, text)``; a carried text of another path is read again. A path the
    robot's defaults give (the stock robots' example-robot-data files) is not carried: the
    plugin finds it on the worker where it is installed. Idempotent.
    """
    out = dict(data)
    robot = out.get("robot")
    robot_name = robot.get("name", "planar2") if isinstance(robot, dict) else None
    for key in ("robot", "model"):
        sec = out.get(key)
        if not isinstance(sec, dict) or not isinstance(sec.get("path"), str):
            continue
        path = os.path.abspath(os.path.expanduser(sec["path"])) if sec["path"].strip() else ""
        sec = {k: v for k, v in sec.items() if k != CARRIED} | {"path": path}
        out[key] = sec
        if not _carries(sec.get("name", robot_name if key == "model" else "planar2")):
            continue
        carried = data[key].get(CARRIED)
        if isinstance(carried, list | tuple) and len(carried) == 2 and carried[0] == path:
            sec[CARRIED] = carried
        elif path:
            text = _read_text(path)
            if text is not None:
                sec[CARRIED] = (path, text)
    return out
