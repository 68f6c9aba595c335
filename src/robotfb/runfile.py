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
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from robotfb.errors import cut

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
        For another extension, or a path (or sidecar) that exists and is not a regular file.
    """
    from robotfb.sim.result import SERIES

    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in SUFFIXES:
        raise ValueError(
            f"{p}: --save takes a .csv, .npz or .parquet file (got {suffix or 'none'!r})"
        )
    for target in (p, sidecar(p)) if suffix == ".csv" else (p,):
        if target.exists() and not target.is_file():  # a FIFO blocks the write until read
            raise ValueError(f"{target}: exists and is not a regular file")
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


#: the largest metadata entry (configuration, settings, units, status) a reader accepts, bytes
MAX_META_BYTES = 16 * 2**20
#: the series of a saved run that have one column per joint / per task coordinate
#: bytes of a series read at a time when a reader keeps every k-th row
READ_BLOCK_BYTES = 1 << 22
JOINT_SERIES = ("q", "dq", "qh", "dqh", "tau")
TASK_SERIES = ("x", "xd", "e")


def load_run(path: str | Path, max_rows: int | None = None) -> SimResult:
    """Read a run written by :func:`save_run` (or an older file without the metadata).

    Parameters
    ----------
    path : str or Path
        A ``.npz``, ``.csv`` (with its sidecar ``.json``, if there is one) or ``.parquet``
        file.
    max_rows : int or None
        Keep at most this many samples (every k-th row, the first included, k the smallest
        stride that fits), read without holding the whole series; None keeps every row.

    Raises
    ------
    ValueError
        For a file that is not a saved run: one line naming the file and what is wrong.
    """
    return read_run(path, max_rows)[0]


def read_run(path: str | Path, max_rows: int | None = None) -> tuple[SimResult, int, int]:
    """:func:`load_run`, and the stride kept and the number of samples in the file."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in SUFFIXES:
        raise ValueError(f"{p}: a saved run is a .npz, .csv or .parquet file")
    if max_rows is not None and max_rows < 1:
        raise ValueError(f"max_rows must be >= 1 (got {max_rows})")
    try:
        if p.stat().st_size == 0:
            raise ValueError(f"{p}: not a saved run (the file is empty)")
        reader = {".npz": _read_npz, ".csv": _read_csv, ".parquet": _read_parquet}[suffix]
        series, meta, stride, total = reader(p, max_rows)
        return _assemble(p, series, meta), stride, total
    except ValueError as exc:
        text = str(exc)
        raise ValueError(
            text if text.startswith(str(p)) else f"{p}: not a saved run ({text})"
        ) from None
    except MemoryError:
        raise ValueError(f"{p}: too large to read whole (read it with max_rows)") from None
    except Exception as exc:  # a damaged file: zip, zlib, numpy header, encoding, EOF errors
        reason = str(exc).strip() or "damaged or truncated"
        raise ValueError(f"{p}: not a saved run ({type(exc).__name__}: {reason})") from None


def _stride(total: int, max_rows: int | None) -> int:
    return 1 if max_rows is None or total <= max_rows else -(-total // max_rows)


def _read_npz(p: Path, max_rows: int | None) -> tuple[dict, dict, int, int]:
    import zipfile

    from numpy.lib import format as npf

    from robotfb.sim.result import SERIES

    meta: dict[str, str] = {}
    series: dict[str, np.ndarray] = {}
    with zipfile.ZipFile(p) as zf:
        infos = {i.filename.removesuffix(".npy"): i for i in zf.infolist()}
        rows = {}
        for name, info in infos.items():
            if name not in SERIES and not (name.endswith("_json") or name == "config_toml"):
                continue  # an entry this version does not read
            with zf.open(info) as f:
                shape, _, dtype = _header(f)
            if dtype.hasobject:
                raise ValueError(f"entry {name!r} holds Python objects (not read)")
            if name in SERIES:
                if dtype.kind not in "fiu":
                    raise ValueError(f"series {name!r} is not real numbers (dtype {dtype})")
                if len(shape) != (1 if name == "t" else 2):
                    want = "(samples,)" if name == "t" else "(samples, columns)"
                    raise ValueError(f"series {name!r} has shape {shape}, expected {want}")
                rows[name] = shape[0]
            elif dtype.kind != "U" or shape != () or info.file_size > MAX_META_BYTES:
                raise ValueError(f"entry {name!r} is not one text (dtype {dtype}, shape {shape})")
        lengths = set(rows.values())
        total = max(lengths) if lengths else 0
        stride = _stride(total, max_rows)
        for name in rows:
            with zf.open(infos[name]) as f:
                read = npf.read_array(f, allow_pickle=False) if stride == 1 else _strided(f, stride)
                series[name] = read
        for name, info in infos.items():
            if name.endswith("_json") or name == "config_toml":
                with zf.open(info) as f:
                    meta[name] = str(npf.read_array(f, allow_pickle=False))
    return series, meta, stride, total


def _header(f: Any) -> tuple[tuple[int, ...], bool, np.dtype]:
    """The shape, Fortran order and dtype of an ``.npy`` stream, read past its header."""
    from numpy.lib import format as npf

    version = npf.read_magic(f)
    if version == (1, 0):
        return npf.read_array_header_1_0(f)
    if version == (2, 0):
        return npf.read_array_header_2_0(f)
    raise ValueError(f"an .npy entry of format version {version} (not read)")


def _strided(f: Any, stride: int) -> np.ndarray:
    """An ``.npy`` stream's array, every ``stride``-th row, read a block of rows at a time."""
    from numpy.lib import format as npf

    shape, fortran, dtype = _header(f)
    if fortran:  # not written by save_run: read whole
        f.seek(0)
        return npf.read_array(f, allow_pickle=False)[::stride]
    per_row = int(np.prod(shape[1:])) * dtype.itemsize
    block = max(stride, READ_BLOCK_BYTES // max(per_row, 1) // stride * stride)
    kept, done = [], 0
    while done < shape[0]:
        n = min(block, shape[0] - done)
        buf = f.read(n * per_row)
        if len(buf) != n * per_row:
            raise ValueError(f"truncated data (ends in row {done + len(buf) // max(per_row, 1)})")
        kept.append(np.frombuffer(buf, dtype=dtype).reshape((n, *shape[1:]))[::stride].copy())
        done += n
    return np.concatenate(kept) if kept else np.empty((0, *shape[1:]), dtype)


def _lines(f: Any) -> Iterator[str]:
    """The lines of a text file; ValueError for one of over :data:`MAX_META_BYTES` characters."""
    while True:
        line = f.readline(MAX_META_BYTES + 1)
        if not line:
            return
        if len(line) > MAX_META_BYTES:
            raise ValueError(f"a line longer than {MAX_META_BYTES} characters")
        yield line


def _read_csv(p: Path, max_rows: int | None) -> tuple[dict, dict, int, int]:
    from robotfb.sim.result import SERIES

    meta: dict[str, str] = {}
    toml_lines, header, total = [], None, 0
    with open(p, encoding="utf-8-sig") as f:  # a byte order mark (a spreadsheet's) skipped
        for line in _lines(f):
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
            elif line.strip():
                total += 1
    if header is None or header[0] != "t":
        raise ValueError(f"{p}: not a saved run (no header row starting with t)")
    cols = _csv_columns(header)
    stride = _stride(total, max_rows)
    kept, index = [], 0
    with open(p, encoding="utf-8-sig") as f:
        lines = _lines(f)
        next(line for line in lines if not line.startswith("#"))  # the header
        for line in lines:
            if line.startswith("#") or not line.strip():
                continue
            if index % stride == 0:
                kept.append(line)
            index += 1
    meta["config_toml"] = "\n".join(toml_lines)
    try:
        table = np.loadtxt(kept, delimiter=",", ndmin=2) if kept else np.empty((0, len(header)))
    except ValueError as exc:
        raise ValueError(f"data rows: {exc}") from None
    if table.shape[1] != len(header):
        raise ValueError(f"{table.shape[1]} columns in the rows, {len(header)} in the header")
    series = {key: table[:, idx[0]] if key == "t" else table[:, idx] for key, idx in cols.items()}
    assert set(series) == set(SERIES)
    side = sidecar(p)
    if side.is_file():
        if side.stat().st_size > MAX_META_BYTES:
            raise ValueError(f"{side}: the metadata file is larger than {MAX_META_BYTES} bytes")
        try:
            doc = json.loads(side.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise ValueError(f"{side}: not the metadata of a saved run ({exc})") from None
        meta.update(_meta_strings(side, doc))
    return series, meta, stride, total


def _meta_strings(where: Path, doc: Any) -> dict[str, str]:
    """The metadata of a sidecar or Parquet schema (one JSON object) as the reader's texts."""
    fmt = doc.get("format", "robotfb run") if isinstance(doc, dict) else None  # or foreign:
    if fmt != "robotfb run" or not {"format", "config_toml", *_META} & set(doc):  # no known key
        why = f"format {fmt!r}" if fmt is not None else "the metadata must be a JSON object"
        raise ValueError(cut(f"{where}: not the metadata of a saved run ({why})", 300))
    text = doc.get("config_toml", "")
    if not isinstance(text, str):
        raise ValueError(f"{where}: config_toml must be text")
    out = {"config_toml": text}
    out.update({f"{key}_json": json.dumps(doc[key]) for key in _META if key in doc})
    return out


def _read_parquet(p: Path, max_rows: int | None) -> tuple[dict, dict, int, int]:
    _, pq = _require_pyarrow(p)
    from robotfb.sim.result import SERIES

    pf = pq.ParquetFile(p)
    raw = (pf.schema_arrow.metadata or {}).get(PARQUET_KEY)
    if raw is not None and len(raw) > MAX_META_BYTES:
        raise ValueError(f"metadata larger than {MAX_META_BYTES} bytes")
    meta = _meta_strings(p, json.loads(raw)) if raw else {}
    header = pf.schema_arrow.names
    if not header or header[0] != "t":
        raise ValueError(f"{p}: not a saved run (no column t first)")
    cols = _csv_columns(header)
    total = pf.metadata.num_rows
    stride = _stride(total, max_rows)
    parts, offset = [], 0
    for i in range(pf.num_row_groups):  # a row group at a time, not the whole file, strided
        g, first = pf.read_row_group(i), -offset % stride
        offset += g.num_rows
        if first < g.num_rows:
            kept = [g.column(n).to_numpy()[first::stride] for n in header]
            parts.append(np.column_stack(kept).astype(float))
    table = np.concatenate(parts) if parts else np.empty((0, len(header)))
    series = {key: table[:, idx[0]] if key == "t" else table[:, idx] for key, idx in cols.items()}
    assert set(series) == set(SERIES)
    return series, meta, stride, total


def _csv_columns(header: list[str]) -> dict[str, list[int]]:
    """The columns of each series in a CSV header (``t,q1,q2,dq1,...``)."""
    from robotfb.sim.result import SERIES

    cols: dict[str, list[int]] = {key: [] for key in SERIES}
    for i, name in enumerate(header):
        key = name.rstrip("0123456789")
        if key not in cols or (key == "t") != (name == "t"):
            raise ValueError(f"unknown column {cut(name)!r} in the header")
        cols[key].append(i)
        number = name[len(key) :]
        if key != "t" and number != str(len(cols[key])):
            raise ValueError(f"column {cut(name)!r} out of order in the header")
    missing = [k for k, v in cols.items() if not v]
    if missing:
        raise ValueError(f"no {', '.join(missing)} in the header")
    if len(cols["t"]) != 1:
        raise ValueError("more than one t column in the header")
    return cols


def _json_dict(meta: dict[str, str], key: str) -> dict[str, Any]:
    text = meta.get(f"{key}_json", "") or "{}"
    try:
        value = json.loads(text)
    except ValueError as exc:
        raise ValueError(f"{key}: not JSON ({exc})") from None
    if not isinstance(value, dict):
        raise ValueError(f"{key}: expected a JSON object, got {type(value).__name__}")
    return value


def _number(value: Any, what: str, none: bool = True) -> float | None:
    if value is None and none:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float) or value != value:
        raise ValueError(f"status: {what} must be a number (got {cut(repr(value))})")
    return float(value)


def _assemble(p: Path, series: dict[str, np.ndarray], meta: dict[str, str]) -> SimResult:
    """The checked series and metadata of a saved run as a :class:`SimResult`."""
    import tomllib

    from robotfb.sim.result import SERIES, SimResult

    missing = [k for k in SERIES if k not in series]
    if missing:
        raise ValueError(f"no {', '.join(missing)}")
    n = len(series["t"])
    if n == 0:
        raise ValueError("no samples")
    if not (np.isfinite(series["t"]).all() and (np.diff(series["t"]) > 0).all()):  # edited
        raise ValueError("the sample times t do not increase (or are not finite)")
    for group in (JOINT_SERIES[:4], ("tau",), TASK_SERIES):
        for key in group:
            shape, columns = series[key].shape, series[group[0]].shape[1]
            if shape[0] != n:
                raise ValueError(f"series {key!r} has {shape[0]} samples, t has {n}")
            if shape[1] < 1 or shape[1] != columns:
                raise ValueError(
                    f"series {key!r} has {shape[1]} columns, {group[0]!r} has {columns}"
                    if key != group[0]
                    else f"series {key!r} has no columns"
                )
    status = _json_dict(meta, "status")
    completed = status.get("completed", True)
    if not isinstance(completed, bool):
        raise ValueError(f"status: completed must be true or false (got {cut(repr(completed))})")
    cause = status.get("stop_cause")
    if cause is not None and not isinstance(cause, str):
        raise ValueError(f"status: stop_cause must be text (got {cut(repr(cause))})")
    res = SimResult(
        **{k: np.asarray(series[k], float) for k in SERIES},
        settings=_json_dict(meta, "settings"),
        completed=completed,
        stop_time=_number(status.get("stop_time"), "stop_time"),
        stop_cause=cause,
        wall_time=_number(status.get("wall_time", 0.0), "wall_time", none=False) or 0.0,
    )
    if not res.completed and res.stop_time is None:
        raise ValueError("status: a stopped run needs a stop_time")
    text = meta.get("config_toml", "")
    if text.strip():
        try:
            res.config = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ValueError(f"configuration: not TOML ({exc})") from None
        section = res.config.get("simulation", {})
        if not isinstance(section, dict):
            raise ValueError("configuration: [simulation] must be a table")
        dt = section.get("dt")
        ok = isinstance(dt, int | float) and not isinstance(dt, bool) and 0 < dt < float("inf")
        res.dt = float(dt) if ok else None
    return res
