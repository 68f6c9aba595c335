"""The rows of a sweep on disk: CSV appended and flushed as runs finish, or Parquet.

* ``.csv``: one header row, then one row per run, appended and flushed when its task finishes
  (numbers written with ``repr``, so they read back exactly; empty = none). A line cut short by
  a hard kill is dropped when the file is read again.
* ``.parquet`` (``pyarrow``, the ``parquet`` extra): the whole file is rewritten (temporary file,
  then rename, so it is always a complete file) at most once a second (less often as it grows:
  at most a tenth of the time goes to rewriting) while the sweep runs and once at its end, after
  Ctrl-C too; a hard kill loses at most the last interval's rows. Its rows are held column-wise
  (about 8 bytes a cell) between rewrites.

One writer at a time: a writer holds an exclusive ``flock`` on ``FILE.lock`` for as long as it
writes; a second sweep on the same file is refused at once, naming the holder's pid (the lock is
the kernel's, so a killed writer never leaves a stale one). Next to the rows,
``FILE.sweep.json`` records the sweep's identity (:meth:`Store.write_identity`): what made the
rows, checked by ``--resume``, and for Parquet the digest of the last complete file written.
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import os
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from robotfb.errors import RobotfbError

SUFFIXES = (".csv", ".parquet")
TEXT_COLUMNS = ("status", "message")

#: the largest identity record ``--resume`` reads (one is a few kB; a sparse file of gigabytes
#: was read whole), bytes
MAX_IDENTITY_BYTES = 16 * 2**20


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
        self._cols: dict[str, list[Any]] = {c: [] for c in self.columns}
        self._fh: Any = None
        self._last = 0.0
        self._cost = 0.0
        self._lock: Any = None
        #: SHA-256 of the Parquet file as last written (None: CSV, or no file yet)
        self.digest: str | None = None
        #: the identity to record next to the file (rewritten with each Parquet digest)
        self.identity: dict[str, Any] | None = None

    # one writer ---------------------------------------------------------------------------------

    @property
    def lock_path(self) -> Path:
        """The lock file, ``FILE.lock``."""
        return self.path.with_name(self.path.name + ".lock")

    @property
    def identity_path(self) -> Path:
        """The identity record, ``FILE.sweep.json``."""
        return self.path.with_name(self.path.name + ".sweep.json")

    def lock(self) -> None:
        """Hold the exclusive lock of ``FILE.lock`` until :meth:`close`.

        Raises
        ------
        RobotfbError
            When another process holds it, or it cannot be created.
        """
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not POSIX: no lock
            return
        lp = self.lock_path
        for _ in range(5):
            try:
                lp.parent.mkdir(parents=True, exist_ok=True)
                fd = os.open(lp, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as exc:
                msg = f"--out {self.path}: cannot create its lock {lp}: {exc}"
                raise RobotfbError(msg) from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                try:
                    holder = os.pread(fd, 32, 0).decode("ascii", "replace").strip() or "?"
                finally:
                    os.close(fd)
                raise RobotfbError(
                    f"--out {self.path} is being written by another robotfb process (pid "
                    f"{holder}, lock {lp}); wait for it to finish, or choose another --out"
                ) from None
            try:  # the file we locked is still the one at that path (not one just replaced)
                same = os.fstat(fd).st_ino == os.stat(lp).st_ino
            except OSError:
                same = False
            if same:
                os.ftruncate(fd, 0)
                os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
                self._lock = fd
                return
            os.close(fd)
        raise RobotfbError(f"--out {self.path}: cannot take its lock {lp}")  # pragma: no cover

    def unlock(self) -> None:
        """Release the lock (the lock file stays: removing it would race a waiting writer)."""
        if self._lock is not None:
            os.close(self._lock)
            self._lock = None

    # identity -----------------------------------------------------------------------------------

    def read_identity(self) -> dict[str, Any] | None:
        """The identity record next to the file, or None when there is none.

        Raises
        ------
        RobotfbError
            When it exists but is not a record written by a sweep.
        """
        ip = self.identity_path
        if not ip.exists():
            return None
        if ip.is_file() and ip.stat().st_size > MAX_IDENTITY_BYTES:  # read whole: bounded
            raise RobotfbError(
                f"--out {self.path}: its identity record {ip} is larger than "
                f"{MAX_IDENTITY_BYTES} bytes: not a sweep's"
            )
        try:
            data = json.loads(ip.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, ValueError) as exc:
            raise RobotfbError(f"--out {self.path}: its identity record {ip} is unreadable: {exc}"
                               ) from None  # fmt: skip
        if not isinstance(data, dict) or not isinstance(data.get("identity"), dict):
            raise RobotfbError(f"--out {self.path}: {ip} is not a sweep's identity record")
        return data

    def write_identity(self, identity: dict[str, Any], pending: str | None = None) -> None:
        """Write the identity record, atomically, with the Parquet file's digest (and the
        digest of the file about to replace it, so that a kill between the two is no loss)."""
        self.identity = identity
        ip = self.identity_path
        tmp = ip.with_name(ip.name + ".tmp")
        digests = [d for d in (self.digest, pending) if d is not None]
        data = {"identity": identity, "parquet_sha256": digests}
        try:
            tmp.write_text(json.dumps(data, indent=1, sort_keys=True), encoding="utf-8")
            os.replace(tmp, ip)
        except OSError as exc:
            raise RobotfbError(f"--out {self.path}: cannot write {ip}: {exc}") from None

    def file_digest(self, path: Path | None = None) -> str | None:
        """SHA-256 of the rows file (Parquet only; None for CSV or no file)."""
        path = self.path if path is None else path
        if not self.parquet or not path.exists():
            return None
        h = hashlib.sha256()
        with path.open("rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
        return h.hexdigest()

    # reading ----------------------------------------------------------------------------------

    def read(self) -> list[dict[str, Any]]:
        """The rows the file holds (empty when there is no file); see :meth:`rows`."""
        return list(self.rows())

    def rows(self) -> Iterator[dict[str, Any]]:
        """The rows the file holds, one at a time (a CSV is read as a stream).

        Raises
        ------
        RobotfbError
            When the file cannot be read or its columns are not this sweep's.
        """
        if not self.path.exists():
            return
        if self.parquet:
            import pyarrow.parquet as pq

            try:
                table = pq.read_table(self.path)
            except Exception as exc:
                raise RobotfbError(f"--out {self.path}: cannot read it as Parquet: {exc}") from None
            self._check_names(table.column_names)
            for r in table.to_pylist():
                yield self._clean(r)
            return
        self._drop_partial_line()
        try:
            with self.path.open(encoding="utf-8", newline="") as fh:
                reader = csv.reader(fh)
                names = next(reader, None)
                if names is None:
                    return
                self._check_names(names)
                for r in reader:
                    if len(r) == len(names):
                        cells = zip(names, r, strict=True)
                        yield self._clean(
                            {k: (v if k in TEXT_COLUMNS else _parse(v)) for k, v in cells}
                        )
        except (OSError, UnicodeDecodeError, csv.Error) as exc:
            raise RobotfbError(f"--out {self.path}: cannot read it: {exc}") from None

    def _drop_partial_line(self) -> None:
        """Cut a last line that a hard kill left without its newline."""
        try:
            with self.path.open("rb+") as fh:
                size = fh.seek(0, os.SEEK_END)
                if size == 0:
                    return
                fh.seek(size - 1)
                if fh.read(1) == b"\n":
                    return
                pos = size
                while pos > 0:
                    step = min(65536, pos)
                    fh.seek(pos - step)
                    block = fh.read(step)
                    k = block.rfind(b"\n")
                    if k >= 0:
                        fh.truncate(pos - step + k + 1)
                        return
                    pos -= step
                fh.truncate(0)
        except OSError as exc:
            raise RobotfbError(f"--out {self.path}: cannot read it: {exc}") from None

    def _check_names(self, names: Sequence[str]) -> None:
        if list(names) != self.columns:
            raise RobotfbError(
                f"--out {self.path}: its columns are not this sweep's (written by another "
                "sweep?); use another --out file"
            )

    @staticmethod
    def _clean(r: dict[str, Any]) -> dict[str, Any]:
        for k, v in r.items():
            if isinstance(v, float) and math.isnan(v) and k not in TEXT_COLUMNS:
                r[k] = math.nan
        return r

    # writing ----------------------------------------------------------------------------------

    def open(self, existing: Sequence[dict[str, Any]] | bool) -> None:
        """Start writing after the rows already in the file (``existing``: those rows, or
        whether there are any; Parquet reads them again to rewrite them)."""
        if self.parquet:
            self._cols = {c: [] for c in self.columns}
            if existing:
                for r in self.rows():
                    self._add(r)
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
            for r in rows:
                self._add(r)
            if time.monotonic() - self._last >= max(1.0, 10 * self._cost):
                self._flush_parquet()
            return
        try:
            for r in rows:
                self._csv.writerow([_cell(r.get(c)) for c in self.columns])
            self._fh.flush()
        except OSError as exc:  # a full disk, a file system gone
            raise RobotfbError(
                f"--out {self.path}: cannot write it: {exc} (the rows written so far are kept; "
                "--resume continues)"
            ) from None

    def close(self) -> None:
        """Write what is pending and close the file (the lock is kept: :meth:`unlock`)."""
        if self.parquet:
            self._flush_parquet()
        elif self._fh is not None:
            self._fh.close()
            self._fh = None

    def _add(self, r: dict[str, Any]) -> None:
        import array

        for c in self.columns:
            v, col = r.get(c), self._cols[c]
            if isinstance(col, array.array):
                if isinstance(v, float):
                    col.append(v)
                    continue
                col = self._cols[c] = list(col)  # a column of floats meets another value
            elif not col and isinstance(v, float) and c not in TEXT_COLUMNS:
                self._cols[c] = array.array("d", [v])  # 8 bytes a value
                continue
            col.append(v)

    def _flush_parquet(self) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        t0 = time.monotonic()
        arrays = {}
        for c, vals in self._cols.items():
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
            pending = self.file_digest(tmp)
            if self.identity is not None:
                self.write_identity(self.identity, pending)
            os.replace(tmp, self.path)
        except OSError as exc:
            raise RobotfbError(f"--out {self.path}: cannot write it: {exc}") from None
        self.digest = pending
        if self.identity is not None:
            self.write_identity(self.identity)
        self._last = time.monotonic()
        self._cost = self._last - t0
