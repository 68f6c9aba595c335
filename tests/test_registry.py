"""The entry-point registry: built-ins found through entry points, suggestions, broken plugins."""

from importlib.metadata import EntryPoint

import pytest

from robotfb import registry
from robotfb.errors import UnknownNameError
from robotfb.registry import Registry


def test_builtins_are_registered_through_entry_points():
    assert "planar2" in registry.robots.names()
    assert "model-free" in registry.observers.names()
    assert "paper" in registry.trajectories.names()
    info = {i.name: i for i in registry.robots.info()}
    assert info["planar2"].package == "robotfb"
    assert info["planar2"].target == "robotfb.robots.planar2:Planar2"
    assert info["planar2"].error is None


def test_unknown_name_suggests():
    with pytest.raises(UnknownNameError, match=r"unknown robot 'plnar2'; did you mean 'planar2'\?"):
        registry.robots.load("plnar2")


def test_unknown_name_without_close_match_lists_available():
    with pytest.raises(UnknownNameError, match=r"\(available: .*planar2"):
        registry.robots.load("zzzzzz")


def test_broken_plugin_is_listed_not_raised():
    reg = Registry("robot", "robotfb.test-nothing")
    reg._eps = {
        "broken": EntryPoint("broken", "robotfb_no_such_module:Thing", "robotfb.test-nothing"),
    }
    items = reg.info()
    assert items[0].name == "broken"
    assert "No module named 'robotfb_no_such_module'" in items[0].error
    with pytest.raises(UnknownNameError, match="registered but failed to load"):
        reg.load("broken")


def test_registry_is_lazy():
    reg = Registry("robot", "robotfb.robots")
    assert reg._eps is None
    reg.names()
    assert reg._eps is not None and reg._loaded == {}
