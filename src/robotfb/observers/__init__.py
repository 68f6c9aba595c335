"""Joint-velocity observers: estimate q' (and q) from sampled joint positions."""

from robotfb.observers.base import Observer

__all__ = ["Observer"]
