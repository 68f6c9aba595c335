"""Saved runs that say how they were made: time series, units, the resolved configuration and
the settings in one file, and their reading back (:meth:`robotfb.sim.result.SimResult.load`).

- ``.npz``: one array per series (``t``, ``q``, ... of :data:`robotfb.sim.result.SERIES`), plus
  the text entries ``config_toml`` (the resolved configuration, as ``robotfb config`` prints
  it), ``settings_json``, ``units_json`` and ``status_json`` (completed, stop time and cause,
  wall time);
- ``.csv``: a header row ``t,q1,q2,dq1,...``, then comment lines (``# `` + the
  configuration's TOML, ``# settings: {json}``, ``# units: {json}``, ``# status: {json}``;
  ``numpy.loadtxt(f, delimiter=",", skiprows=1)`` and ``pandas.read_csv(f, comment="#")`` skip
  them), then one row per sample (10 significant digits).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from robotfb.sim.result import SimResult

UNITS = {
    "t": "s",
    "q": "rad (m for prismatic joints)",
    "dq": "rad/s",
    "qh": "rad",
    "dqh": "rad/s",
    "x": "m (pose tasks: m for x y z, rad for the rotation vector)",
    "xd": "as x",
    "e": "as x",
    "tau": "N m (N for prismatic joints)",
}


def _json(obj: Any) -> str:
    from robotfb.report import to_json

    return to_json(obj)


def _status(res: SimResult) -> dict[str, Any]:
    return {
        "completed": res.completed,
        "stop_time": res.stop_time,
        "stop_cause": res.stop_cause,
        "wall_time": res.wall_time,
    }


def _config_toml(res: SimResult) -> str:
    cfg = getattr(res, "config", None)
    if not cfg:
        return ""
    from robotfb.config_toml import dumps

    return dumps(cfg, "robotfb run configuration (resolved)")


def save_run(res: SimResult, path: str | Path) -> Path:
    """Write ``res`` to ``path`` (``.csv`` or ``.npz``, see the module docstring)."""
    from robotfb.sim.result import SERIES

    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in (".csv", ".npz"):
        raise ValueError(f"{p}: --save takes a .csv or .npz file (got {suffix or 'none'!r})")
    p.parent.mkdir(parents=True, exist_ok=True)
    meta = {
        "config_toml": _config_toml(res),
        "settings_json": _json(res.settings),
        "units_json": _json(UNITS),
        "status_json": _json(_status(res)),
    }
    if suffix == ".csv":
        names, table = res.columns()
        lines = [f"# {line}" if line else "#" for line in meta["config_toml"].splitlines()]
        for key in ("settings", "units", "status"):
            lines.append(f"# {key}: " + json.dumps(json.loads(meta[f"{key}_json"])))
        with open(p, "w", encoding="utf-8") as f:
            # the header row first, so that readers skipping one row keep working; numpy and
            # pandas (comment="#") skip the metadata lines
            f.write(",".join(names) + "\n" + "\n".join(lines) + "\n")
            np.savetxt(f, table, delimiter=",", fmt="%.10g")
    else:  # through a file object: numpy would append ".npz" to a name like run.NPZ
        arrays = {k: getattr(res, k) for k in SERIES}
        with open(p, "wb") as f:
            np.savez_compressed(f, **arrays, **{k: np.array(v) for k, v in meta.items()})
    return p


def load_run(path: str | Path) -> SimResult:
    """Read a run written by :func:`save_run` (or an older file without the metadata).

    Raises
    ------
    ValueError
        For a file that is not a saved run.
    """
    import tomllib

    from robotfb.sim.result import SERIES, SimResult

    p = Path(path)
    suffix = p.suffix.lower()
    meta: dict[str, str] = {}
    series: dict[str, np.ndarray] = {}
    if suffix == ".npz":
        try:
            with np.load(p, allow_pickle=False) as z:
                for k in z.files:
                    if k.endswith("_json") or k == "config_toml":
                        meta[k] = str(z[k])
                    else:
                        series[k] = z[k]
        except (OSError, ValueError) as exc:
            raise ValueError(f"{p}: not a saved run ({exc})") from None
    elif suffix == ".csv":
        toml_lines, header, rows = [], None, []
        with open(p, encoding="utf-8") as f:
            for line in f:
                if line.startswith("#"):
                    body = line[2:].rstrip("\n") if line.startswith("# ") else ""
                    for key in ("settings", "units", "status"):
                        if body.startswith(f"{key}: "):
                            meta[f"{key}_json"] = body[len(key) + 2 :]
                            break
                    else:
                        toml_lines.append(body)
                elif header is None:
                    header = line.strip().split(",")
                else:
                    rows.append(line)
        if header is None or header[0] != "t":
            raise ValueError(f"{p}: not a saved run (no header row starting with t)")
        meta["config_toml"] = "\n".join(toml_lines)
        table = np.loadtxt(rows, delimiter=",", ndmin=2) if rows else np.empty((0, len(header)))
        for key in SERIES:
            cols = [i for i, h in enumerate(header) if h == key or _is_col(h, key)]
            series[key] = table[:, cols[0]] if key == "t" else table[:, cols]
    else:
        raise ValueError(f"{p}: a saved run is a .npz or .csv file")
    missing = [k for k in SERIES if k not in series]
    if missing:
        raise ValueError(f"{p}: not a saved run (no {', '.join(missing)})")
    status = json.loads(meta.get("status_json", "{}") or "{}")
    res = SimResult(
        **{k: np.asarray(series[k], float) for k in SERIES},
        settings=json.loads(meta.get("settings_json", "{}") or "{}"),
        completed=bool(status.get("completed", True)),
        stop_time=status.get("stop_time"),
        stop_cause=status.get("stop_cause"),
        wall_time=float(status.get("wall_time", 0.0) or 0.0),
    )
    text = meta.get("config_toml", "")
    if text.strip():
        res.config = tomllib.loads(text)
        dt = res.config.get("simulation", {}).get("dt")
        res.dt = float(dt) if isinstance(dt, int | float) else None
    return res


def _is_col(name: str, key: str) -> bool:
    return name.startswith(key) and name[len(key) :].isdigit()
