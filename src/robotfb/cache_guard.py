"""Key numba's on-disk cache of the kernels by the content of the sources they are made of.

numba checks a cached function against its own source file only, but the kernels inline
kernels of other modules, in two ways:

- by name: a kernel calls a kernel it imports (the driver calls the controller's, the
  sensing's and the integrators' kernels; the tree family calls the tree kernels and the
  linear algebra). Each kernel's cache is stamped with the digest of its module and of every
  kernel module that module imports, transitively (:func:`stamp`); numba discards a cache
  whose stamp differs, so an edit recompiles the kernels of the edited module and of the
  modules that import it, and nothing else.
- by argument: :func:`robotfb.sim.driver.run_chunk` receives the robot families' and the
  observer's kernels as arguments, and numba keys each compiled driver by its argument types.
  A kernel's type is named by its identifier (:func:`identifier`):
  ``robotfb-kernel:module.name@digest``, with the digest of its module as above. After an
  edit of one observer's module (a plugin's included) its kernels have new identifiers: the
  drivers compiled with that observer no longer match and are compiled afresh, the drivers of
  every other observer and robot are loaded from the cache.

The index keys are written as plain strings and tuples (a kernel by its identifier, not as a
pickled function), so reading an index never imports a plugin; an entry of a kernel whose
module has since changed is dropped from the index, its data file deleted, when the index is
next written, and so are the data files of an index whose stamp changed.

Which modules a kernel is made of (the digests, the imports followed, the closure) is
:mod:`robotfb.kernel_sources`.

numba freezes a kernel's global constants into its code, so the stamp covers more than the
text (:func:`stamp`, evaluated when a kernel is first compiled or loaded, not when it is
defined): the values of every module-level constant (numbers, strings, tuples of them, numpy
arrays, enumerations and their members) of each module of the closure as this process holds
them (a constant computed at import, or imported from a module without kernels, included), and
the version of the distribution each module belongs to (a plugin's).

Several processes may share a cache (the suite's workers, the compile helper next to the run
it compiles for, a lab's runs): numba's own index gives a new entry the first free number and
writes the index and the data file one after the other, so two processes adding entries at
once can leave an index naming one signature's data file with another signature's code (a
driver called with the wrong record types: a segfault). Here a data file is named by the
digest of its key and holds the key, it is written before the index, and the index is merged
under an exclusive lock (:meth:`_Index.save`); a data file whose key is not the one asked for
is never used (:meth:`_Index.load`).

The cache never stops a run: an entry that cannot be read (truncated, garbage, written by a
plugin since uninstalled) is compiled afresh and rewritten, a cache that cannot be written is
bypassed (the kernel compiled in memory), each with a one-line warning on stderr
(:func:`warn`).
"""

from __future__ import annotations

import contextlib
import enum
import hashlib
import importlib.util
import itertools
import sys
import types as pytypes
import weakref
from collections.abc import Callable, Iterator
from functools import cache
from pathlib import Path
from typing import Any

from numba.core import caching, types
from numba.core.typing import Signature

from robotfb.kernel_sources import closure, digest, package, roots, source_stamp

#: ``module.name`` -> digest of every kernel made in this process (see :func:`identifier`)
LIVE: dict[str, str] = {}
PREFIX = "robotfb-kernel:"


_WARNED: set[str] = set()


def warn(message: str) -> None:
    """One line on stderr, once per message in a process (``robotfb: warning: ...``)."""
    if message not in _WARNED:
        _WARNED.add(message)
        sys.stderr.write(f"robotfb: warning: {message}\n")


_SIMPLE = (int, float, complex, bool, str, bytes, type(None))


def _value(v: Any) -> Any:
    """A hashable form of a constant numba could freeze, or None for anything else."""
    import numpy as np

    if isinstance(v, _SIMPLE):
        return (type(v).__name__, repr(v))
    if isinstance(v, np.generic):
        return (v.dtype.str, repr(v.item()))
    if isinstance(v, np.ndarray):
        return (v.dtype.str, v.shape, hashlib.sha1(np.ascontiguousarray(v).tobytes()).hexdigest())
    if isinstance(v, tuple):
        parts = [_value(x) for x in v]
        if all(p is not None for p in parts):
            return (type(v).__qualname__, tuple(parts))
    if isinstance(v, enum.Enum):  # numba freezes a member's value
        return (type(v).__qualname__, v.name, _value(v.value))
    if isinstance(v, type) and issubclass(v, enum.Enum):  # Mode.A in a kernel: its members
        return (v.__qualname__, tuple((k, _value(m.value)) for k, m in v.__members__.items()))
    return None


_FILES: dict[str, Path] = {}
_NAMES: dict[Path, str] = {}


def _file_of(m: Any) -> Path | None:
    f = getattr(m, "__file__", None)
    if not isinstance(f, str) or not f:
        return None
    if f not in _FILES:
        _FILES[f] = Path(f).resolve()
    return _FILES[f]


def _module_of(path: Path) -> pytypes.ModuleType | None:
    """The imported module whose file is ``path``, or None."""
    m = sys.modules.get(_NAMES.get(path, ""))
    if m is not None and _file_of(m) == path:
        return m
    for name, m in list(sys.modules.items()):
        if _file_of(m) == path:
            _NAMES[path] = name
            return m
    return None


def _imported(path: Path) -> pytypes.ModuleType | None:
    """The module of file ``path``, imported now if it was not (so that a stamp does not
    depend on the order in which a process imports its modules), or None."""
    m = _module_of(path)
    if m is not None:
        return m
    pkg = package(path)
    name = pkg if path.stem == "__init__" else ".".join(p for p in (pkg, path.stem) if p)
    try:
        m = importlib.import_module(name)
    except Exception:  # not importable by that name: its text only
        return None
    f = getattr(m, "__file__", None)
    return m if f and Path(f).resolve() == path else None


def constants(path: Path) -> str:
    """The digest of the module-level constants of the module loaded from ``path`` (its
    values in this process; imported for this when it was not)."""
    m = _imported(path)
    if m is None:
        return "not-imported"
    h = hashlib.sha256()
    for k, v in sorted(vars(m).items(), key=lambda kv: kv[0]):
        if k.startswith("__"):
            continue
        key = _value(v)
        if key is not None:
            h.update(repr((k, key)).encode())
    return h.hexdigest()


@cache
def _versions() -> dict[str, str]:
    """Top-level package -> the versions of the distributions providing it."""
    from importlib import metadata

    out: dict[str, str] = {}
    try:
        for top, dists in metadata.packages_distributions().items():
            vs = []
            for d in sorted(set(dists)):
                try:
                    vs.append(f"{d}=={metadata.version(d)}")
                except Exception:  # a broken distribution's metadata
                    vs.append(d)
            out[top] = ",".join(vs)
    except Exception:
        pass
    return out


@cache
def _package_version(top: str) -> str:
    """``name==version`` of the distribution named like the top-level package ``top`` (found
    in a few milliseconds), else the versions of the distributions that provide it
    (:func:`_versions`: reads every installed distribution's file list, about 1 s of CPU,
    paid only for a package whose distribution has another name)."""
    from importlib import metadata

    try:
        d = metadata.distribution(top)
        return f"{d.metadata['Name']}=={d.version}"
    except Exception:  # no distribution of that name (or broken metadata)
        return _versions().get(top, "")


def version_of(path: Path) -> str:
    """The distribution version(s) of the top-level package of module file ``path``."""
    pkg = package(path) or path.stem
    return _package_version(pkg.split(".")[0])


def stamp(path: str | Path) -> str:
    """The digest of what a kernel of module file ``path`` is compiled from: the sources of
    :func:`closure` (content only: a copy of the project elsewhere has the same), their
    module-level constants (:func:`constants`) and their distributions' versions. A kernel's
    cache evaluates it at the kernel's first compilation or cache look-up."""
    p = Path(path).resolve()
    if not p.is_file():
        return "no-source"
    files = closure(p)
    # (a module imported afresh, a file read afresh: computed anew)
    key = (p, tuple((digest(f), _token(_imported(f))) for f in files))
    if key not in _STAMPS:
        h = hashlib.sha256()
        for f in files:
            h.update(f"{digest(f)} {constants(f)} {version_of(f)}\n".encode())
        _STAMPS[key] = h.hexdigest()
    return _STAMPS[key]


_STAMPS: dict[Any, str] = {}
_TOKENS: weakref.WeakKeyDictionary[Any, int] = weakref.WeakKeyDictionary()
_COUNT = itertools.count(1)


def _token(m: pytypes.ModuleType | None) -> int:
    """A number of its own for each module object of this process (0 for None)."""
    if m is None:
        return 0
    if m not in _TOKENS:
        _TOKENS[m] = next(_COUNT)
    return _TOKENS[m]


def identifier(fn: Callable[..., Any], full: bool = True) -> str:
    """A kernel's stable identifier, ``robotfb-kernel:module.name@digest`` (16 hex digits of
    :func:`stamp` of its module, or with ``full=False`` of :func:`source_stamp`, for numba's
    in-process identity at definition), the same in every process compiled from the same
    sources and constants."""
    name = f"{fn.__module__}.{fn.__qualname__}"
    if not full:
        return f"{PREFIX}{name}@{source_stamp(fn.__code__.co_filename)[:16]}"
    d = stamp(fn.__code__.co_filename)[:16]
    LIVE[name] = d
    return f"{PREFIX}{name}@{d}"


def plain(obj: Any) -> Any:
    """A numba signature (or type) as nested tuples of strings: a kernel by its identifier, a
    record (namedtuple) by its class's name, its field names and their types."""
    if isinstance(obj, types.Dispatcher):
        py = getattr(obj.dispatcher, "py_func", None)
        return ("kernel", identifier(py) if py is not None else str(obj.dispatcher._uuid))
    if isinstance(obj, types.BaseNamedTuple):  # its class by name, so its fields too: a
        cls = type(obj)  # kernel reads a field by its position
        return (f"{cls.__module__}.{cls.__qualname__}", plain(obj.key), tuple(obj.fields))
    if isinstance(obj, types.Type):
        cls = type(obj)
        return (f"{cls.__module__}.{cls.__qualname__}", plain(obj.key))
    if isinstance(obj, Signature):
        return ("signature", plain(obj.args), plain(obj.return_type))
    if isinstance(obj, (tuple, list)):
        return tuple(plain(o) for o in obj)
    if isinstance(obj, type):
        return f"{obj.__module__}.{obj.__qualname__}"
    if obj is None or isinstance(obj, (str, int, float, bool, bytes)):
        return obj
    return repr(obj)


def _kernels_in(key: Any) -> list[str]:
    if isinstance(key, tuple):
        if len(key) == 2 and key[0] == "kernel" and isinstance(key[1], str):
            return [key[1]]
        return [u for k in key for u in _kernels_in(k)]
    return []


def stale(key: Any) -> bool:
    """An index key that names a kernel of this process's modules with another digest, or a
    kernel of a package that is no longer installed."""
    for u in _kernels_in(key):
        if u.startswith(PREFIX):
            name, _, d = u[len(PREFIX) :].rpartition("@")
            if name in LIVE and LIVE[name] != d:
                return True
            if name not in LIVE and not roots(name.split(".")[0]):
                return True
    return False


#: the first item of an index's stamp and of every data file (another layout: not read)
LAYOUT = "robotfb-cache-2"


@contextlib.contextmanager
def _locked(path: str) -> Iterator[None]:
    """An exclusive advisory lock on file ``path`` (created) while the block runs; no lock
    where the platform has no ``fcntl`` (the keyed data files still cannot be mixed up)."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - Windows
        yield
        return
    with open(path, "a+b") as f:
        fcntl.flock(f.fileno(), fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f.fileno(), fcntl.LOCK_UN)


def _key_digest(key: Any) -> str:
    """24 hex digits naming the data file of index key ``key`` (nested tuples of strings,
    numbers and bytes: their repr is the same in every process)."""
    return hashlib.sha256(repr(key).encode()).hexdigest()[:24]


class _Index(caching.IndexDataCacheFile):
    """numba's index and data files, safe for concurrent writers (data files named by their
    key's digest and holding the key; the index merged under a lock); entries of changed
    kernels dropped on writing. The ``source_stamp`` may be a callable, evaluated at the first
    read or write."""

    def save(self, key: Any, data: Any) -> None:
        """Write the data file of ``key`` (holding the key), then merge the entry into the
        index as it is on disk now, both under the index's lock: a concurrent writer's entry
        is kept, and no entry names a file written for another key."""
        name = f"{self._index_name[: -len('.nbi')]}.{_key_digest(key)}.nbc"
        with _locked(self._index_path + ".lock"):
            self._save_data(name, (LAYOUT, key, data))
            overloads = self._load_index()
            overloads[key] = name
            self._save_index(overloads)

    def load(self, key: Any) -> Any:
        """The data of ``key``, or None: not in the index, its file gone, or a file that does
        not hold that key (never used: a one-line warning)."""
        name = self._load_index().get(key)
        if name is None:
            return None
        try:
            stored = self._load_data(name)
        except OSError:  # removed by a writer since the index was read
            return None
        if isinstance(stored, tuple) and len(stored) == 3 and stored[0] == LAYOUT:
            if stored[1] == key:
                return stored[2]
        warn(
            f"ignored a compiled-code cache file that does not hold the entry its index names "
            f"({self._data_path(name)}); compiling it afresh"
        )
        return None

    @property
    def _source_stamp(self) -> Any:
        if callable(self._stamp):
            self._stamp = self._stamp()
        return self._stamp

    @_source_stamp.setter
    def _source_stamp(self, value: Any) -> None:
        self._stamp = value

    def _load_index(self) -> dict[Any, str]:
        try:
            return super()._load_index()
        except Exception:  # an index of numba's own format naming what no longer exists
            return {}

    def _save_index(self, overloads: dict[Any, str]) -> None:
        kept = {k: v for k, v in overloads.items() if not stale(k)}
        super()._save_index(kept)
        keep = set(kept.values())
        base = self._index_name[: -len(".nbi")]
        for f in Path(self._cache_path).glob(f"{base}.*.nbc"):
            if f.name not in keep:
                try:
                    f.unlink()
                except OSError:
                    pass


class KernelCache(caching.FunctionCache):
    """numba's cache of one kernel, stamped with :func:`stamp` and keyed by :func:`plain`."""

    def __init__(self, py_func: Callable[..., Any]) -> None:
        super().__init__(py_func)
        path = py_func.__code__.co_filename
        self._kname = f"{py_func.__module__}.{py_func.__qualname__}"
        self._cache_file = _Index(
            cache_path=self._cache_path,
            filename_base=self._impl.filename_base,
            source_stamp=lambda: (LAYOUT, stamp(path)),
        )

    def _index_key(self, sig: Any, codegen: Any) -> Any:
        sig_key, *rest = super()._index_key(sig, codegen)
        return (plain(sig_key), *rest)

    def load_overload(self, sig: Any, target_context: Any) -> Any:
        """numba's load; an entry that cannot be read is compiled afresh (and rewritten)."""
        try:
            return super().load_overload(sig, target_context)
        except Exception as exc:  # truncated, garbage, or naming what is not installed
            warn(
                f"ignored an unreadable compiled-code cache entry of {self._kname} in "
                f"{self._cache_path} ({type(exc).__name__}: {_first_line(exc)}); compiling it "
                "afresh"
            )
            return None

    def save_overload(self, sig: Any, data: Any) -> None:
        """numba's save; a cache that cannot be written is bypassed."""
        try:
            super().save_overload(sig, data)
        except Exception as exc:  # read-only, full disk, ...
            warn(
                f"could not write the compiled-code cache in {self._cache_path} "
                f"({type(exc).__name__}: {_first_line(exc)}); compiled code is kept in memory "
                "only (set NUMBA_CACHE_DIR to a writable directory)"
            )


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0][:200] if text else "no message"


def keyed(dispatcher: Any, cached: bool = True) -> Any:
    """Give a numba dispatcher (made with ``cache=False``) its :func:`identifier` and, when
    ``cached``, a :class:`KernelCache`; returns it."""
    py = getattr(dispatcher, "py_func", None)
    if py is None:  # NUMBA_DISABLE_JIT: the Python function itself
        return dispatcher
    dispatcher._set_uuid(identifier(py, full=False))
    if cached:
        try:
            dispatcher._cache = KernelCache(py)
        except Exception as exc:  # no writable location (numba: "no locator available")
            warn(
                f"no writable compiled-code cache for {py.__module__} ({_first_line(exc)}); "
                "compiling in memory only (set NUMBA_CACHE_DIR to a writable directory)"
            )
    return dispatcher
