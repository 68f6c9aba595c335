"""Keep numba's on-disk cache of the compiled kernels true to their sources.

numba validates a cached function by its own source file only. The compiled driver
(:func:`robotfb.sim.driver.run_chunk`) and the family kernels inline kernels of other modules
(the tree kernels, the linear algebra, every observer, the controller, a plugin's observer), so
after an edit or an upgrade of one of those modules numba would load a stale driver without a
word. This module keeps a stamp, a hash of the source of every module that holds kernels, in the
driver's cache folder; when it differs, it deletes the cached machine code of those modules
(``*.nbi``, ``*.nbc``), and numba compiles afresh.

:func:`check_package` runs when :mod:`robotfb.kernels` is imported, before any kernel is
compiled or loaded in the process; :func:`check_files` is called by the engine with the source
files of a plugin's kernels before the driver runs them.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Iterable
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
STAMP = "robotfb-kernel-sources.json"
_checked: set[str] = set()
_seen: set[str] = set()  # file names as the kernels give them
#: the digest of every kernel source file as this process checked it (at import, and at the
#: first run of a plugin's kernels): the sources its compiled code comes from
SOURCES: dict[str, str] = {}


def _kernel_files() -> list[Path]:
    """The package's modules that hold compiled code (they import numba or the kernels)."""
    out = []
    for f in sorted(PACKAGE.rglob("*.py")):
        text = f.read_text(encoding="utf-8", errors="replace")
        if "njit" in text or "@kernel" in text:
            out.append(f)
    return out


def _cache_dir(py_file: Path) -> Path | None:
    """Where numba keeps the cache of functions defined in ``py_file`` (its own rules)."""
    from numba.core import caching

    impl = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl", None)
    if impl is None:  # another numba: no guard (numba's own per-file check remains)
        return None

    def probe() -> None:  # numba's locators read only the first line number of a function
        pass

    for cls in impl._locator_classes:
        loc = cls.from_function(probe, str(py_file))
        if loc is not None:
            return Path(loc.get_cache_path())
    return None


def _digest(files: Iterable[Path]) -> dict[str, str]:
    return {str(f): hashlib.sha1(f.read_bytes()).hexdigest() for f in files}


def _purge(files: Iterable[Path]) -> None:
    for d in {_cache_dir(f) for f in files} - {None}:
        for pattern in ("*.nbi", "*.nbc"):
            for c in d.glob(pattern):  # type: ignore[union-attr]
                try:
                    c.unlink()
                except OSError:
                    pass


def _sync(files: list[Path], purge_with: list[Path]) -> None:
    """Compare ``files`` with the stamp; purge the caches of ``purge_with`` on a change."""
    stamp_dir = _cache_dir(PACKAGE / "sim" / "driver.py")
    if stamp_dir is None:
        return
    stamp = stamp_dir / STAMP
    try:
        old = json.loads(stamp.read_text())
    except (OSError, ValueError):
        old = None
    now = _digest(files)
    SOURCES.update(now)
    if old is None or any(old.get(f, h) != h for f, h in now.items()):
        _purge(purge_with)
    merged = {**(old or {}), **now}
    if merged != old:
        try:
            stamp_dir.mkdir(parents=True, exist_ok=True)
            tmp = stamp.with_name(f"{STAMP}.{os.getpid()}")
            tmp.write_text(json.dumps(merged, indent=0, sort_keys=True))
            tmp.replace(stamp)
        except OSError:  # a read-only cache: numba itself falls back to recompiling
            pass


def check_package() -> None:
    """Purge the package's compiled caches when any kernel module's source changed."""
    if "package" in _checked or os.environ.get("ROBOTFB_NO_CACHE_GUARD"):
        return
    _checked.add("package")
    files = _kernel_files()
    _sync(files, files)


def changed(sources: dict[str, str]) -> list[str]:
    """The files of ``sources`` (path -> digest, as :data:`SOURCES`) whose content differs now."""
    out = []
    for f, h in sources.items():
        try:
            if hashlib.sha1(Path(f).read_bytes()).hexdigest() != h:
                out.append(f)
        except OSError:
            out.append(f)
    return out


def check_files(paths: Iterable[str]) -> None:
    """Before the driver runs kernels from ``paths`` (a plugin's modules): purge the driver's
    cache (and theirs) when one of them changed since the driver was compiled with it."""
    raw = set(paths) - _seen  # a run's kernels are known after the first: no file system calls
    if not raw:
        return
    _seen.update(raw)
    new = sorted({str(Path(p).resolve()) for p in raw} - _checked)
    new = [p for p in new if not p.startswith(str(PACKAGE)) and Path(p).is_file()]
    if not new or os.environ.get("ROBOTFB_NO_CACHE_GUARD"):
        return
    _checked.update(new)
    files = [Path(p) for p in new]
    _sync(files, [*files, PACKAGE / "sim" / "driver.py"])
