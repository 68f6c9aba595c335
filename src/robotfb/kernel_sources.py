"""The kernel modules a source file is made of: each file's digest as this process first read
it, the kernel modules it imports (found without importing them) and their transitive
closure. :mod:`robotfb.cache_guard` stamps each kernel's cache with these (and the modules'
constants and versions); :mod:`robotfb.sim.precompile` compares the digests to see an edit.

A module counts as a kernel module when its text holds ``@kernel``, ``njit`` or ``numba`` (a
module of ``@overload``, ``@intrinsic`` or ``@register_jitable`` helpers is compiled into the
kernels that call them too); imports of the standard library, numba, numpy, llvmlite and scipy
are not followed.
"""

from __future__ import annotations

import hashlib
import importlib.util
import re
import sys
from functools import cache
from pathlib import Path

#: the digest (sha1) of each source file as this process first read it: the sources its
#: kernels are compiled from
SOURCES: dict[str, str] = {}
_NOT_FOLLOWED = {"numba", "numpy", "llvmlite", "scipy", *sys.stdlib_module_names}


def digest(path: Path) -> str:
    """The sha1 of ``path``'s content, as this process first read it (:data:`SOURCES`)."""
    key = str(path)
    if key not in SOURCES:
        SOURCES[key] = hashlib.sha1(path.read_bytes()).hexdigest()
    return SOURCES[key]


def changed(sources: dict[str, str]) -> list[str]:
    """The files of ``sources`` (path -> digest, as :data:`SOURCES`) whose content differs now
    (the compile helper's check, :mod:`robotfb.sim.precompile`)."""
    out = []
    for f, h in sources.items():
        try:
            if hashlib.sha1(Path(f).read_bytes()).hexdigest() != h:
                out.append(f)
        except OSError:
            out.append(f)
    return out


@cache
def roots(top: str) -> tuple[Path, ...]:
    """The directories of the top-level package ``top`` (or its one file), found without
    importing it."""
    mod = sys.modules.get(top)
    try:
        if mod is not None:
            locs = getattr(mod, "__path__", None) or [getattr(mod, "__file__", None)]
        else:
            spec = importlib.util.find_spec(top)
            locs = (spec.submodule_search_locations or [spec.origin]) if spec else []
    except (ImportError, ValueError, AttributeError):
        return ()
    return tuple(Path(p) for p in locs if p)


@cache
def _module_file(name: str) -> Path | None:
    """The source file of module ``name`` (a package's ``__init__.py``), or None."""
    top, *rest = name.split(".")
    if top in _NOT_FOLLOWED:
        return None
    for root in roots(top):
        if root.suffix == ".py":
            if not rest and root.is_file():
                return root.resolve()
            continue
        d = root
        for i, part in enumerate(rest):
            last = i == len(rest) - 1
            if (d / part / "__init__.py").is_file():
                d = d / part
            elif last and (d / f"{part}.py").is_file():
                return (d / f"{part}.py").resolve()
            else:
                break
        else:
            init = d / "__init__.py"
            if init.is_file():
                return init.resolve()
    return None


def package(path: Path) -> str:
    """The dotted package of module file ``path`` (its directories with an ``__init__.py``)."""
    parts = []
    d = path.parent
    while (d / "__init__.py").is_file():
        parts.append(d.name)
        d = d.parent
    return ".".join(reversed(parts))


@cache
def _is_kernel_module(path: Path) -> bool:
    text = path.read_text(encoding="utf-8", errors="replace")
    return "@kernel" in text or "njit" in text or "numba" in text


#: an import statement at the start of a line (a docstring's line that reads as one only adds
#: a dependency: the stamp may be stricter, never looser)
_IMPORT = re.compile(
    r"^[ \t]*(?:from[ \t]+(\.*[\w.]*)[ \t]+import[ \t]+(\([^)]*\)|[^\n#;]*)"
    r"|import[ \t]+([^\n#;]+))",
    re.M,
)


def _names(text: str) -> list[str]:
    """``a, b as c`` or ``(a,\n b)`` -> ``["a", "b"]``."""
    text = text.strip().strip("()").replace("\\", " ")
    return [p.split()[0] for p in text.split(",") if p.split()]


@cache
def imports(path: Path) -> tuple[Path, ...]:
    """The kernel modules that ``path`` imports (anywhere in it), as resolved files. The
    statements are found by a regular expression, not by parsing (a parse of the kernel
    modules cost more than their import)."""
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError:
        return ()
    names: list[str] = []
    for m in _IMPORT.finditer(text):
        base, what, plain = m.groups()
        if plain is not None:
            names += _names(plain)
            continue
        level = len(base) - len(base.lstrip("."))
        base = base[level:]
        if level:
            pkg = package(path).split(".")
            up = pkg[: len(pkg) - level + 1] if level > 1 else pkg
            base = ".".join([p for p in up if p] + ([base] if base else []))
        if base:
            names.append(base)
            names += [f"{base}.{n}" for n in _names(what)]
    out = []
    for name in dict.fromkeys(names):
        f = _module_file(name)
        if f is not None and f != path and f not in out and _is_kernel_module(f):
            out.append(f)
    return tuple(out)


@cache
def closure(path: Path) -> tuple[Path, ...]:
    """``path`` and every kernel module it imports, transitively, sorted."""
    seen = {path}
    todo = [path]
    while todo:
        for f in imports(todo.pop()):
            if f not in seen:
                seen.add(f)
                todo.append(f)
    return tuple(sorted(seen))


def source_stamp(path: str | Path) -> str:
    """The digest of the sources of :func:`closure` only (what a kernel is made of when it is
    defined, before its module has finished importing)."""
    p = Path(path).resolve()
    if not p.is_file():
        return "no-source"
    h = hashlib.sha256()
    for d in sorted(digest(f) for f in closure(p)):
        h.update(d.encode())
    return h.hexdigest()
