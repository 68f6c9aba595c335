"""Entry-point registries of robots, observers, trajectories and controllers.

Each registry reads one entry-point group (``robotfb.robots``, ``robotfb.observers``,
``robotfb.trajectories``, ``robotfb.controllers``) through :mod:`importlib.metadata`, lazily on
first query and never at import. The built-ins register through robotfb's own entry points,
exactly like third-party plugins. An entry point names a class (or factory) with a
``description`` attribute (or a docstring), an ``Options`` pydantic model, and a constructor
taking those options.

Listing imports the plugin modules to read their descriptions but builds no model; a plugin
that fails to import is listed as broken with its error instead of crashing the CLI.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field
from importlib.metadata import EntryPoint, entry_points
from typing import Any

from robotfb.errors import UnknownNameError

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

    def _entry_points(self) -> dict[str, EntryPoint]:
        if self._eps is None:
            self._eps = {ep.name: ep for ep in entry_points(group=self.group)}
        return self._eps

    def names(self) -> list[str]:
        """Registered names, sorted."""
        return sorted(self._entry_points())

    def load(self, name: str) -> Any:
        """The class or factory registered under ``name``.

        Raises
        ------
        UnknownNameError
            When no plugin of that name is registered (with close matches), or it fails to load.
        """
        eps = self._entry_points()
        if name not in eps:
            raise UnknownNameError(self.unknown_message(name))
        if name not in self._loaded:
            try:
                self._loaded[name] = eps[name].load()
            except Exception as exc:  # a broken plugin is a user-facing error, not a crash
                raise UnknownNameError(
                    f"{self.kind} {name!r} is registered but failed to load: "
                    f"{type(exc).__name__}: {exc}"
                ) from exc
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
                item.error = str(exc.__cause__ or exc)
            else:
                desc = getattr(obj, "description", None) or (obj.__doc__ or "").strip()
                item.description = desc.splitlines()[0] if desc else ""
            out.append(item)
        return out


robots = Registry("robot", GROUPS["robot"])
observers = Registry("observer", GROUPS["observer"])
trajectories = Registry("trajectory", GROUPS["trajectory"])
controllers = Registry("controller", GROUPS["controller"])
