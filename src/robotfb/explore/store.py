"""The rows of a sweep on disk: CSV appended and flushed as runs finish, or Parquet.

* ``.csv``: one header row, then one row per run, appended and flushed when its task finishes
  (numbers written with ``repr``, so they read back exactly; empty = none). A line cut short by
  a hard kill is dropped when the file is read again.
* ``.parquet`` (``pyarrow``, the ``parquet`` extra): the whole file is rewritten (temporary file,
  then rename, so it is always a complete file) at most once a second while the sweep runs and
  once at its end, after Ctrl-C too; a hard kill loses at most the last second's rows.
"""

from __future__ import annotations

import csv
import io
import math
import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from robotfb.errors import RobotfbError

SUFFIXES = (".csv", ".parquet")
TEXT_COLUMNS = ("status", "message")


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    return str(v)


def _parse(v: str) -> Any:
    if v == "":
        return None
    try:
        return int(v)
    except ValueError:
        pass
    try:
        return float(v)
    except ValueError:
        return v


class Store:
    """Rows of one sweep in ``path`` with fixed ``columns``."""

    def __init__(self, path: Path, columns: Sequence[str]) -> None:
        self.path = Path(path)
        self.columns = list(columns)
        suffix = self.path.suffix.lower()
        if suffix not in SUFFIXES:
            raise RobotfbError(f"--out {self.path}: the file must end in .csv or .parquet")
        if self.path.is_dir():
            raise RobotfbError(f"--out {self.path} is a directory")
        self.parquet = suffix == ".parquet"
        if self.parquet:
            try:
                import pyarrow  # noqa: F401
            except ImportError:
                raise RobotfbError(
                    f"--out {self.path}: Parquet needs pyarrow (pip install 'robotfb[parquet]')"
                ) from None
        self._rows: list[dict[str, Any]] = []
        self._fh: Any = None
        self._last = 0.0

    # reading ----------------------------------------------------------------------------------

    def read(self) -> list[dict[str, Any]]:
        """The rows the file holds (empty when there is no file).

        Raises
        ------
        RobotfbError
            When the file's columns are not this sweep's.
        """
        if not self.path.exists():
            return []
        if self.parquet:
            import pyarrow.parquet as pq

            try:
                table = pq.read_table(self.path)
            except Exception as exc:
                raise RobotfbError(f"--out {self.path}: cannot read it as Parquet: {exc}") from None
            names = table.column_names
            rows = table.to_pylist()
        else:
            try:
                text = self.path.read_text(encoding="utf-8")
            except (OSError, UnicodeDecodeError) as exc:
                raise RobotfbError(f"--out {self.path}: cannot read it: {exc}") from None
            if text and not text.endswith("\n"):  # a line cut short by a hard kill
                text = text[: text.rfind("\n") + 1]
                self.path.write_text(text, encoding="utf-8")
            lines = list(csv.reader(io.StringIO(text, newline="")))
            if not lines:
                return []
            names, body = lines[0], lines[1:]
            rows = [
                {k: (v if k in TEXT_COLUMNS else _parse(v)) for k, v in zip(names, r, strict=True)}
                for r in body
                if len(r) == len(names)
            ]
        if list(names) != self.columns:
            raise RobotfbError(
                f"--out {self.path}: its columns are not this sweep's (written by another "
                "sweep?); use another --out file"
            )
        for r in rows:
            for k, v in r.items():
                if isinstance(v, float) and math.isnan(v) and k not in TEXT_COLUMNS:
                    r[k] = math.nan
        return rows

    # writing ----------------------------------------------------------------------------------

    def open(self, existing: list[dict[str, Any]]) -> None:
        """Start writing after ``existing`` rows (those already in the file, or none)."""
        if self.parquet:
            self._rows = list(existing)
            return
        new = not self.path.exists() or not existing
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._fh = self.path.open("w" if new else "a", encoding="utf-8", newline="")
        except OSError as exc:
            raise RobotfbError(f"--out {self.path}: cannot write it: {exc}") from None
        self._csv = csv.writer(self._fh)
        if new:
            self._csv.writerow(self.columns)
            self._fh.flush()

    def write(self, rows: list[dict[str, Any]]) -> None:
        """Append finished rows."""
        if self.parquet:
            self._rows += rows
            if time.monotonic() - self._last >= 1.0:
                self._flush_parquet()
            return
        for r in rows:
            self._csv.writerow([_cell(r.get(c)) for c in self.columns])
        self._fh.flush()

    def close(self) -> None:
        """Write what is pending and close the file."""
        if self.parquet:
            self._flush_parquet()
        elif self._fh is not None:
            self._fh.close()
            self._fh = None

    def _flush_parquet(self) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        data: dict[str, list[Any]] = {c: [r.get(c) for r in self._rows] for c in self.columns}
        arrays = {}
        for c, vals in data.items():
            if c in TEXT_COLUMNS or any(isinstance(v, str) for v in vals):
                arrays[c] = pa.array([None if v is None else str(v) for v in vals], pa.string())
            elif c == "run":
                arrays[c] = pa.array(vals, pa.int64())
            else:
                arrays[c] = pa.array([None if v is None else float(v) for v in vals], pa.float64())
        tmp = self.path.with_name(self.path.name + ".tmp")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            pq.write_table(pa.table(arrays), tmp)
            os.replace(tmp, self.path)
        except OSError as exc:
            raise RobotfbError(f"--out {self.path}: cannot write it: {exc}") from None
        self._last = time.monotonic()
