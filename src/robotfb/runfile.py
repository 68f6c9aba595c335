"""Saved runs that say how they were made: time series, units, the resolved configuration and
the settings, and their reading back (:meth:`robotfb.sim.result.SimResult.load`).

Every format carries the same metadata: ``config_toml`` (the resolved configuration, as
``robotfb config`` prints it), ``settings`` (every setting of the run), ``units`` (per series),
``columns`` (per column: its unit) and ``status`` (completed, stop time and cause, wall time).

- ``.csv``: plain CSV, a header row ``t,q1,q2,dq1,...`` and one row per sample (10 significant
  digits), which ``pandas.read_csv(f)`` and ``polars.read_csv(f)`` read with their default
  arguments; the metadata go in a sidecar JSON file of the same name (``run.csv`` ->
  ``run.json``, see :func:`sidecar`);
- ``.npz``: one array per series (``t``, ``q``, ... of :data:`robotfb.sim.result.SERIES`), plus
  the text entries ``config_toml``, ``settings_json``, ``units_json``, ``columns_json`` and
  ``status_json``; exact (the float64 values as computed);
- ``.parquet``: one float64 column per CSV column, exact, with the metadata (JSON) in the
  schema's metadata under the key ``robotfb`` (needs pyarrow: ``pip install robotfb[parquet]``);
  ``pyarrow.parquet.read_schema(f).metadata[b"robotfb"]``.

CSV files of older versions, with the metadata as ``#`` lines after the header, still load.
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
#: the suffixes :func:`save_run` writes
SUFFIXES = (".csv", ".npz", ".parquet")
#: the key of the metadata in a Parquet file's schema metadata
PARQUET_KEY = b"robotfb"
_META = ("settings", "units", "columns", "status")


def sidecar(path: str | Path) -> Path:
    """The metadata file of a saved ``.csv`` run: the same name with ``.json``."""
    return Path(path).with_suffix(".json")


def written_files(path: str | Path) -> list[Path]:
    """The files :func:`save_run` wrote for ``path`` (a ``.csv`` has its sidecar)."""
    p = Path(path)
    return [p, sidecar(p)] if p.suffix.lower() == ".csv" else [p]


def _status(res: SimResult) -> dict[str, Any]:
    return {
        "completed": res.completed,
        "stop_time": res.stop_time,
        "stop_cause": res.stop_cause,
        "wall_time": res.wall_time,
    }


def _config_toml(res: SimResult) -> str:
    if not res.config:
        return ""
    from robotfb.config_toml import dumps

    return dumps(res.config, "robotfb run configuration (resolved)")


def column_units(names: list[str]) -> dict[str, str]:
    """The unit of each flat column (``q1`` -> the unit of ``q``)."""
    out = {}
    for name in names:
        key = name.rstrip("0123456789")
        out[name] = UNITS.get(key, "")
    return out


def metadata(res: SimResult) -> dict[str, Any]:
    """The metadata every saved run carries (plain JSON values; see the module docstring)."""
    from robotfb.report import to_json

    names, _ = res.columns()
    meta = {
        "format": "robotfb run",
        "config_toml": _config_toml(res),
        "settings": res.settings,
        "units": UNITS,
        "columns": column_units(names),
        "status": _status(res),
    }
    return json.loads(to_json(meta))


def _require_pyarrow(p: Path) -> Any:
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:  # pragma: no cover - pyarrow is a dev dependency
        raise ValueError(f"{p}: Parquet needs pyarrow (pip install 'robotfb[parquet]')") from None
    return pa, pq


def save_run(res: SimResult, path: str | Path) -> Path:
    """Write ``res`` to ``path`` (``.csv`` + sidecar ``.json``, ``.npz`` or ``.parquet``).

    Returns
    -------
    Path
        The data file (for ``.csv``, :func:`sidecar` names the metadata file beside it).

    Raises
    ------
    ValueError
        For another extension.
    """
    from robotfb.sim.result import SERIES

    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in SUFFIXES:
        raise ValueError(
            f"{p}: --save takes a .csv, .npz or .parquet file (got {suffix or 'none'!r})"
        )
    p.parent.mkdir(parents=True, exist_ok=True)
    meta = metadata(res)
    if suffix == ".csv":
        names, table = res.columns()
        with open(p, "w", encoding="utf-8") as f:
            f.write(",".join(names) + "\n")
            np.savetxt(f, table, delimiter=",", fmt="%.10g")
        sidecar(p).write_text(json.dumps(meta, indent=2) + "\n", encoding="utf-8")
    elif suffix == ".parquet":
        pa, pq = _require_pyarrow(p)
        names, table = res.columns()
        tab = pa.table({n: table[:, i] for i, n in enumerate(names)})
        tab = tab.replace_schema_metadata({PARQUET_KEY: json.dumps(meta).encode()})
        pq.write_table(tab, p)
    else:  # through a file object: numpy would append ".npz" to a name like run.NPZ
        arrays = {k: getattr(res, k) for k in SERIES}
        text = {"config_toml": meta["config_toml"]}
        text.update({f"{k}_json": json.dumps(meta[k], indent=2) for k in _META})
        with open(p, "wb") as f:
            np.savez_compressed(f, **arrays, **{k: np.array(v) for k, v in text.items()})
    return p


def _read_legacy_csv(p: Path) -> tuple[list[str] | None, list[str], dict[str, Any]]:
    """Header, data lines and metadata of a CSV (``#`` metadata lines of older versions)."""
    toml_lines, header, rows = [], None, []
    meta: dict[str, Any] = {}
    with open(p, encoding="utf-8") as f:
        for line in f:
            if line.startswith("#"):
                body = line[2:].rstrip("\n") if line.startswith("# ") else ""
                for key in ("settings", "units", "status"):
                    if body.startswith(f"{key}: "):
                        meta[key] = json.loads(body[len(key) + 2 :])
                        break
                else:
                    toml_lines.append(body)
            elif header is None:
                header = line.strip().split(",")
            elif line.strip():
                rows.append(line)
    if toml_lines:
        meta["config_toml"] = "\n".join(toml_lines)
    return header, rows, meta


def _split(p: Path, header: list[str], table: np.ndarray) -> dict[str, np.ndarray]:
    from robotfb.sim.result import SERIES

    series: dict[str, np.ndarray] = {}
    if not header or header[0] != "t":
        raise ValueError(f"{p}: not a saved run (no header row starting with t)")
    for key in SERIES:
        cols = [i for i, h in enumerate(header) if h == key or _is_col(h, key)]
        if cols:
            series[key] = table[:, cols[0]] if key == "t" else table[:, cols]
    return series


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
    meta: dict[str, Any] = {}
    series: dict[str, np.ndarray] = {}
    if suffix == ".npz":
        try:
            with np.load(p, allow_pickle=False) as z:
                for k in z.files:
                    if k.endswith("_json"):
                        meta[k[: -len("_json")]] = json.loads(str(z[k]) or "{}")
                    elif k == "config_toml":
                        meta[k] = str(z[k])
                    else:
                        series[k] = z[k]
        except (OSError, ValueError) as exc:
            raise ValueError(f"{p}: not a saved run ({exc})") from None
    elif suffix == ".csv":
        header, rows, meta = _read_legacy_csv(p)
        if header is None:
            raise ValueError(f"{p}: not a saved run (no header row starting with t)")
        try:
            table = np.loadtxt(rows, delimiter=",", ndmin=2) if rows else np.empty((0, len(header)))
        except ValueError as exc:
            raise ValueError(f"{p}: not a saved run ({exc})") from None
        series = _split(p, header, table)
        side = sidecar(p)
        if side.is_file():
            try:
                meta.update(json.loads(side.read_text(encoding="utf-8")))
            except (OSError, ValueError) as exc:
                raise ValueError(f"{side}: not the metadata of a saved run ({exc})") from None
    elif suffix == ".parquet":
        _, pq = _require_pyarrow(p)
        try:
            tab = pq.read_table(p)
        except (OSError, ValueError) as exc:
            raise ValueError(f"{p}: not a saved run ({exc})") from None
        raw = (tab.schema.metadata or {}).get(PARQUET_KEY)
        meta = json.loads(raw) if raw else {}
        names = tab.column_names
        table = np.column_stack([tab.column(n).to_numpy() for n in names]) if names else None
        series = _split(p, names, table if table is not None else np.empty((0, 0)))
    else:
        raise ValueError(f"{p}: a saved run is a .npz, .csv or .parquet file")
    missing = [k for k in SERIES if k not in series]
    if missing:
        raise ValueError(f"{p}: not a saved run (no {', '.join(missing)})")
    status = meta.get("status") or {}
    res = SimResult(
        **{k: np.asarray(series[k], float) for k in SERIES},
        settings=meta.get("settings") or {},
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
