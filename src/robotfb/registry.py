"""Entry-point registries of robots, observers, trajectories and controllers.

Each registry reads one entry-point group (``robotfb.robots``, ``robotfb.observers``,
``robotfb.trajectories``, ``robotfb.controllers``) through :mod:`importlib.metadata`, lazily on
first query and never at import. The built-ins register through robotfb's own entry points,
exactly like third-party plugins. An entry point names a class (or factory) with a
``description`` attribute (or a docstring), an ``Options`` pydantic model, and a constructor
taking those options.

Listing imports the plugin modules to read their descriptions but builds no model; a plugin
that fails to import (even by raising SystemExit) is listed as broken with its error instead of
crashing the CLI. A plugin registering the name of one of robotfb's built-ins does not replace
it: the built-in is used and the plugin is listed as shadowed, with the way out (another name);
two plugins of one name are both refused until one is renamed or uninstalled.

A plugin's failure while a run is built or runs (its constructor, its Python step, or its
compiled kernels: an exception, a wrong signature, numba's typing errors) is attributed to it
by :func:`blame`: one line naming the plugin, its entry point and package
(:class:`PluginError`).
"""

from __future__ import annotations

import difflib
import os
import re
import sys
import traceback
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from importlib.metadata import EntryPoint, entry_points
from typing import Any

from robotfb.errors import RobotfbError, UnknownNameError, cut

#: the distribution of the built-in plugins
BUILTIN = "robotfb"

GROUPS = {
    "robot": "robotfb.robots",
    "observer": "robotfb.observers",
    "trajectory": "robotfb.trajectories",
    "controller": "robotfb.controllers",
}


@dataclass
class PluginInfo:
    """One registered plugin: its name, the distribution providing it, a description."""

    name: str
    package: str
    target: str
    description: str = ""
    error: str | None = None


@dataclass
class Registry:
    """A lazily filled registry of one plugin kind."""

    kind: str
    group: str
    _eps: dict[str, EntryPoint] | None = field(default=None, repr=False)
    _loaded: dict[str, Any] = field(default_factory=dict, repr=False)
    #: entry points not used: a plugin's entry point of a built-in's name (shadowed), or the
    #: entry points of a name two plugins register (clashing, none used)
    _shadowed: list[EntryPoint] = field(default_factory=list, repr=False)
    _clashes: dict[str, list[EntryPoint]] = field(default_factory=dict, repr=False)

    def _entry_points(self) -> dict[str, EntryPoint]:
        if self._eps is None:
            by_name: dict[str, list[EntryPoint]] = {}
            for ep in entry_points(group=self.group):
                same = by_name.setdefault(ep.name, [])
                if all((package(o), o.value) != (package(ep), ep.value) for o in same):
                    same.append(ep)  # one distribution found twice on the path is one entry
            self._eps = {}
            for name, eps in by_name.items():
                builtin = [ep for ep in eps if package(ep) == BUILTIN]
                if builtin:
                    self._eps[name] = builtin[0]
                    self._shadowed += [ep for ep in eps if package(ep) != BUILTIN]
                elif len(eps) == 1:
                    self._eps[name] = eps[0]
                else:
                    self._clashes[name] = eps
        return self._eps

    def names(self) -> list[str]:
        """Registered names, sorted (a name two plugins register included)."""
        return sorted({*self._entry_points(), *self._clashes})

    def load(self, name: str) -> Any:
        """The class or factory registered under ``name``.

        Raises
        ------
        UnknownNameError
            When no plugin of that name is registered (with close matches), or it fails to load.
        """
        eps = self._entry_points()
        if name in self._clashes:
            who = " and ".join(describe(ep) for ep in self._clashes[name])
            raise UnknownNameError(
                f"{self.kind} {name!r} is registered by two plugins ({who}); uninstall one, "
                "or rename its entry point"
            )
        if name not in eps:
            raise UnknownNameError(self.unknown_message(name))
        if name not in self._loaded:
            try:
                obj = eps[name].load()
            except (Exception, SystemExit) as exc:  # a broken plugin is an error, not a crash
                raise UnknownNameError(
                    f"{self.kind} {name!r} is registered but failed to load: "
                    f"{type(exc).__name__}: {exc}"
                ) from exc
            why = not_a_plugin(self.kind, obj)
            if why is not None:  # else an AttributeError deep in the build
                err = UnknownNameError(
                    f"{self.kind} {name!r} ({describe(eps[name])}) is not "
                    f"{'an' if self.kind[0] in 'aeiou' else 'a'} {self.kind} plugin: {why}"
                )
                raise err from TypeError(why)
            self._loaded[name] = obj
        return self._loaded[name]

    def unknown_message(self, name: str) -> str:
        """'unknown robot 'x'; did you mean ...? available: ...'."""
        names = self.names()
        close = difflib.get_close_matches(name, names, n=3, cutoff=0.5)
        hint = f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
        return f"unknown {self.kind} {name!r}{hint} (available: {', '.join(names) or 'none'})"

    def info(self) -> list[PluginInfo]:
        """Name, source package and one-line description of every plugin (no model built)."""
        out = []
        for name, ep in sorted(self._entry_points().items()):
            pkg = ep.dist.name if ep.dist is not None else "?"
            item = PluginInfo(name=name, package=pkg, target=ep.value)
            try:
                obj = self.load(name)
            except UnknownNameError as exc:
                cause = exc.__cause__
                item.error = f"{type(cause).__name__}: {cause}" if cause else str(exc)
            else:
                desc = getattr(obj, "description", None) or (obj.__doc__ or "").strip()
                item.description = desc.splitlines()[0] if desc else ""
            out.append(item)
        for ep in self._shadowed:
            out.append(PluginInfo(
                name=ep.name, package=package(ep), target=ep.value,
                error=f"shadowed: {ep.name!r} is a built-in of robotfb, which is used; register "
                "this plugin under another name",
            ))  # fmt: skip
        for name, eps in sorted(self._clashes.items()):
            for ep in eps:
                out.append(PluginInfo(
                    name=name, package=package(ep), target=ep.value,
                    error=f"{name!r} is registered by {len(eps)} plugins: none is used "
                    "(uninstall one or rename its entry point)",
                ))  # fmt: skip
        return out

    def entry_point_of(self, obj: Any, exact: bool = False) -> EntryPoint | None:
        """The entry point whose class or factory made ``obj`` (an instance or a class);
        ``exact``: only the entry point that loaded that very class or names it, not another
        one of the same top-level module (a package may provide plugins of several kinds)."""
        cls = obj if isinstance(obj, type) else type(obj)
        for name, loaded in self._loaded.items():
            if loaded is cls:
                return self._entry_points()[name]
        spelled = f"{cls.__module__}:{cls.__qualname__}"
        for ep in self._entry_points().values():
            if ep.value.replace(" ", "") == spelled and package(ep) != BUILTIN:
                return ep
        if exact:
            return None
        top = cls.__module__.split(".")[0]
        for ep in self._entry_points().values():
            if ep.module.split(".")[0] == top and package(ep) != BUILTIN:
                return ep
        return None


#: the class a plugin of each kind derives from (docs/plugins.md); a robot may instead
#: implement the Robot protocol, and must have its methods
PLUGIN_BASES = {
    "observer": ("robotfb.observers.base", "ObserverBase"),
    "trajectory": ("robotfb.trajectories.base", "TrajectoryBase"),
    "controller": ("robotfb.control.base", "ControllerBase"),
}
ROBOT_METHODS = ("kinematics", "mass", "coriolis", "gravity", "forward_dynamics", "default_q0")


def not_a_plugin(kind: str, obj: Any) -> str | None:
    """Why ``obj``, what an entry point of ``kind`` named, cannot be built as that kind's
    plugin (``cls(options, context)``), or None: it must be a class, derived from the kind's
    base class (:data:`PLUGIN_BASES`) or, for a robot, with the Robot protocol's methods."""
    if not isinstance(obj, type):
        shown = getattr(obj, "__qualname__", None) or cut(repr(obj), 80)
        return f"it names {type(obj).__name__} {shown}, not a class"
    if kind in PLUGIN_BASES:
        import importlib

        module, name = PLUGIN_BASES[kind]
        base = getattr(importlib.import_module(module), name)
        if not issubclass(obj, base):
            return f"class {obj.__qualname__} does not derive from {module}.{name}"
    elif kind == "robot":
        missing = [m for m in ROBOT_METHODS if not callable(getattr(obj, m, None))]
        if missing:
            return f"class {obj.__qualname__} has no {', '.join(missing)} (the Robot protocol)"
    return None


def package(ep: EntryPoint) -> str:
    """The distribution providing ``ep`` ("?" when unknown)."""
    dist = getattr(ep, "dist", None)
    return dist.name if dist is not None else "?"


def describe(ep: EntryPoint) -> str:
    """``entry point eso = robotfb_observers.eso:ESO of package robotfb-observers``."""
    return f"entry point {ep.name} = {ep.value} of package {package(ep)}"


class PluginError(RobotfbError):
    """A plugin failed (its constructor, Python step or kernels); the message names it.

    ``exit_code``: 2 for a failure while a run is built (as bad input), 1 while it runs.
    """

    def __init__(self, message: str, exit_code: int = 1) -> None:
        super().__init__(message)
        self.exit_code = exit_code


#: numba's dispatcher refusing the arguments of a kernel call (no Python frame of the kernel)
_ARITY = re.compile(
    r"too many arguments|not enough arguments|missing argument|positional arguments? but \d+ "
    r"(?:was|were) given|required positional argument"
)
_DRIVER = os.path.join(os.path.dirname(os.path.abspath(__file__)), "sim", "driver.py")
_ANSI = re.compile(r"\x1b\[[0-9;]*m")


def _reason(exc: BaseException) -> str:
    """The first informative line of ``exc`` (numba's pipeline headers and colours skipped)."""
    lines = [_ANSI.sub("", x).strip() for x in str(exc).splitlines()]
    useful = [x for x in lines if x and not x.startswith(("Failed in ", "During: "))]
    return f"{type(exc).__name__}: {cut(useful[0] if useful else '(no message)', 240)}"


def _plugins(objs: Iterable[Any]) -> list[tuple[Registry, EntryPoint, str]]:
    """The third-party plugins among ``objs`` (blocks or classes): registry, entry point and
    the directory of the plugin's top-level package. An object's own entry point (the one that
    loaded its class, in any registry) comes before one found by its module alone."""
    out: list[tuple[Registry, EntryPoint, str]] = []
    kinds = (robots, observers, trajectories, controllers)
    for obj in objs:
        found = [(reg, reg.entry_point_of(obj, exact=True)) for reg in kinds]
        found = [(r, e) for r, e in found if e is not None]
        if not found:
            found = [(r, r.entry_point_of(obj)) for r in kinds]
        for reg, ep in found:
            if ep is None or package(ep) == BUILTIN:
                continue
            mod = sys.modules.get(ep.module.split(".")[0])
            path = getattr(mod, "__file__", None) or ""
            root = os.path.dirname(path) if path.endswith("__init__.py") else path
            if all(ep is not e for _, e, _ in out):
                out.append((reg, ep, root))
    return out


def loaded_plugins() -> list[Any]:
    """Every third-party plugin class or factory loaded so far, of every kind (for a command
    that runs plugin code outside a run: a theorem check, a linearisation)."""
    out = []
    for reg in (robots, observers, trajectories, controllers):
        for name, obj in reg._loaded.items():
            ep = reg._entry_points().get(name)
            if ep is not None and package(ep) != BUILTIN:
                out.append(obj)
    return out


def _owner(hits: list[tuple[Registry, EntryPoint, str]], exc: BaseException) -> int:
    """Which of ``hits`` (plugins whose source the traceback passes through) raised ``exc``:
    the one whose class defines the innermost plugin frame's function (several plugins of one
    module share its file), else the first."""
    roots = [root for _, _, root in hits if root]
    frames = [
        f for f in traceback.extract_tb(exc.__traceback__) if f.filename.startswith(tuple(roots))
    ]
    for fr in reversed(frames):
        for i, (reg, ep, _) in enumerate(hits):
            obj = reg._loaded.get(ep.name)
            for klass in getattr(obj, "__mro__", (obj,)):
                for value in vars(klass).values() if hasattr(klass, "__dict__") else ():
                    code = getattr(getattr(value, "__func__", value), "__code__", None)
                    if code is not None and (code.co_filename, code.co_name) == (
                        fr.filename,
                        fr.name,
                    ):
                        return i
    return 0


def plugin_error(obj: Any, reason: str, when: str = "during the run") -> PluginError | None:
    """A :class:`PluginError` naming the plugin that made ``obj`` with ``reason`` (its step
    returned something robotfb cannot use), or None for a built-in block."""
    found = _plugins([obj])
    if not found:
        return None
    reg, ep, _ = found[0]
    return _failed(reg, ep, when, cut(reason, 240))


def _failed(reg: Registry, ep: EntryPoint, when: str, reason: str) -> PluginError:
    """The error of plugin ``ep`` of ``reg`` failing ``when``: exit 2 while the run was built
    (bad input), else 1 (a run that failed)."""
    code = 2 if when == "while the run was built" else 1
    return PluginError(
        f"{reg.kind} plugin {ep.name!r} ({describe(ep)}) failed {when}: {reason}", code
    )


def attribute_loaded(exc: BaseException, when: str) -> PluginError | None:
    """:func:`attribute` among every loaded plugin, for an exception whose traceback passes
    through a plugin's own source (code outside a run: no guess from numba's errors)."""
    found = _plugins(loaded_plugins())
    files = [f.filename for f in traceback.extract_tb(exc.__traceback__)]
    hit = [x for x in found if x[2] and any(f.startswith(x[2]) for f in files)]
    return attribute([hit[_owner(hit, exc)][1].load()], exc, when) if hit else None


def is_interrupt(exc: BaseException) -> bool:
    """Whether ``exc`` is the command line's Ctrl-C exit (raised by its SIGINT handler in
    whatever code was running), not a plugin's own ``sys.exit``."""
    tb = traceback.extract_tb(exc.__traceback__)
    return bool(tb) and tb[-1].name == "_interrupted"


def attribute(objs: Iterable[Any], exc: BaseException, when: str) -> PluginError | None:
    """A :class:`PluginError` naming the plugin among ``objs`` whose code ``exc`` came from
    (its traceback, or the source file named in a numba error), else None."""
    found = _plugins(objs)
    if not found:
        return None
    files = [f.filename for f in traceback.extract_tb(exc.__traceback__)]
    text = f"{' '.join(files)} {exc}"
    hit = [x for x in found if x[2] and x[2] in text]
    arity = isinstance(exc, TypeError) and _ARITY.search(str(exc)) is not None
    numba = (
        type(exc).__module__.startswith("numba")
        or any(f"{os.sep}numba{os.sep}" in f for f in files[-1:])
        or (arity and files[-1:] == [_DRIVER])  # a kernel called with the wrong arguments
    )
    if not hit and len(found) == 1 and numba:
        hit = found  # numba's error compiling or calling the one plugin's kernels
    if not hit:
        return None
    reg, ep, _ = hit[_owner(hit, exc)]
    return _failed(reg, ep, when, _reason(exc))


@contextmanager
def blame(objs: Iterable[Any], when: str = "during the run", whole: bool = False) -> Iterator[None]:
    """Turn an exception raised by a third-party plugin among ``objs`` into a
    :class:`PluginError` (others, and robotfb's own errors, pass unchanged); ``whole``: the
    body is the one plugin's own call (its constructor), whatever code of its base classes the
    exception comes from."""
    try:
        yield
    except (RobotfbError, KeyboardInterrupt, MemoryError):
        raise
    except (Exception, SystemExit) as exc:  # a plugin's sys.exit is its failure, not the end
        if isinstance(exc, SystemExit) and is_interrupt(exc):
            raise
        objs = list(objs)
        err = attribute(objs, exc, when)
        if err is None and whole and len(objs) == 1 and not isinstance(exc, ValueError | OSError):
            # (a ValueError or OSError of the constructor is bad input: the build names its field)
            err = plugin_error(objs[0], _reason(exc), when)
        if err is None:
            raise
        raise err from exc


robots = Registry("robot", GROUPS["robot"])
observers = Registry("observer", GROUPS["observer"])
trajectories = Registry("trajectory", GROUPS["trajectory"])
controllers = Registry("controller", GROUPS["controller"])
