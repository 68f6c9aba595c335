"""A sweep's identity: everything besides the flags that makes its rows (the resolved base
configuration with the contents of the files it reads, the metric window ``--transient``, the
versions of robotfb and its plugins), recorded next to the rows (``FILE.sweep.json``) and
compared by ``--resume`` (:func:`check_identity`): a file made by anything else is refused,
naming what differs (a file that changed since is named first).

A trajectory file's content travels with the tasks
(:func:`robotfb.trajectories.from_file.carry`); the identity and the sweep's hash key on its
SHA-256 digest (:func:`digested`), not on the content itself.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any

from robotfb.errors import RobotfbError


def digest(obj: Any) -> str:
    """A short SHA-256 of ``obj`` as sorted JSON."""
    text = json.dumps(obj, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def digested(data: dict[str, Any]) -> dict[str, Any]:
    """``data`` with a carried trajectory file's content replaced by its digest."""
    from robotfb.trajectories.from_file import CARRY

    tr = data.get("trajectory")
    if not isinstance(tr, dict) or not tr.get(CARRY):
        return data
    return {**data, "trajectory": {**tr, CARRY: list(tr[CARRY][:2])}}


def file_digests(obj: Any, found: dict[str, str]) -> None:
    """SHA-256 of every file a ``path`` setting of the resolved configuration names."""
    if isinstance(obj, dict):
        for k, v in obj.items():
            if k == "path" and isinstance(v, str) and v and os.path.isfile(v):
                h = hashlib.sha256()
                try:
                    with open(v, "rb") as fh:
                        for block in iter(lambda: fh.read(1 << 20), b""):
                            h.update(block)
                    found[v] = h.hexdigest()[:16]
                except OSError:
                    found[v] = "unreadable"
            else:
                file_digests(v, found)
    elif isinstance(obj, list | tuple):
        for v in obj:
            file_digests(v, found)


def identity(p: Any, transient: float) -> dict[str, Any]:
    """Everything besides the flags that makes a sweep's rows (module docstring): digests of
    the resolved base configuration (every default filled in, a URDF's text included) and of
    the files it names, the metric window and the versions of robotfb and its plugins."""
    from robotfb import __version__
    from robotfb.trajectories.from_file import CARRY

    resolved = digested(p.base.setup.config.model_dump(mode="json"))
    files: dict[str, str] = {}
    carried = resolved["trajectory"].get(CARRY)
    if carried:  # a trajectory file's content: its digest names it (another file: refused)
        files[carried[0]] = carried[1][:16]
    file_digests(resolved, files)
    return {
        "sweep": p.fingerprint,
        "config": digest([resolved, digested(p.base.data)]),
        "files": files,
        "transient": float(transient),
        "robotfb": __version__,
        "plugins": _plugin_versions(p.base.setup.config),
    }


def _plugin_versions(cfg: Any) -> dict[str, str]:
    """``kind/name -> distribution version`` of the blocks of the base configuration."""
    from importlib import metadata

    out: dict[str, str] = {}
    for kind, sec in (("robots", cfg.robot), ("observers", cfg.observer),
                      ("trajectories", cfg.trajectory)):  # fmt: skip
        for ep in metadata.entry_points(group=f"robotfb.{kind}"):
            if ep.name == sec.name and ep.dist is not None:
                out[f"{kind}/{sec.name}"] = f"{ep.dist.metadata['Name']} {ep.dist.version}"
    return out


_WHAT = {
    "sweep": "other flags or another base configuration (--config, --set, --robot, --duration, "
    "--method, --samples, --sample-seed, --seeds, --vary)",
    "config": "another base configuration (the configuration file, --set, or an option changed)",
    "transient": "another --transient",
    "robotfb": "another robotfb version",
    "plugins": "other plugin versions",
}


def check_identity(old: dict[str, Any] | None, new: dict[str, Any], out: Path, rows: bool) -> None:
    """Refuse to resume rows made by anything other than this sweep (module docstring).

    Raises
    ------
    RobotfbError
        Naming what differs.
    """
    if old is None:
        if rows:
            raise RobotfbError(
                f"--out {out} has rows but no identity record ({out.name}.sweep.json next to "
                "it: made by an older robotfb, or moved without it), so its rows cannot be "
                "checked against this sweep; use another --out file"
            )
        return
    ident = old["identity"]
    old_files = ident.get("files", {})
    for path, digest in new["files"].items():
        if old_files.get(path) not in (None, digest):
            raise RobotfbError(
                f"--out {out}: {path} changed since its rows were made; use another --out file"
            )
    for key, what in _WHAT.items():
        if ident.get(key) != new[key]:
            detail = ""
            if key in ("transient", "robotfb"):
                detail = f" ({ident.get(key)!r}; this sweep's is {new[key]!r})"
            raise RobotfbError(f"--out {out}: its rows were made with {what}{detail}; "
                               "use another --out file")  # fmt: skip
    if old_files.keys() != new["files"].keys():
        raise RobotfbError(
            f"--out {out}: its rows were made from other files ({', '.join(old_files) or 'none'})"
            "; use another --out file"
        )
