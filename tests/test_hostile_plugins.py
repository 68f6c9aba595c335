"""Hostile plugins and library calls (issue 25). A plugin whose import raises SystemExit is
listed as broken next to the built-ins; one registering a built-in's name does not replace it
(listed as shadowed); two of one name are refused. A plugin failing in its constructor, its
Python step or its kernels (raising, a wrong signature, allocating) is one line naming it, its
entry point and package: exit 2 while the run is built, 1 while it runs, and in a batch that
run's result, not the end of the batch. The library API refuses wrong types and ranges."""

from __future__ import annotations

from importlib.metadata import EntryPoint
from pathlib import Path

import numpy as np
import pytest

from hostile_support import run
from robotfb import registry
from robotfb.registry import PluginError

DATA = Path(__file__).parent / "data"
SHORT = ["--duration", "0.02", "--set", 'simulation.engine="reference"']
PLUGINS = {
    "ctor-raises": "CtorRaises",
    "step-raises": "StepRaises",
    "kernel-raises": "KernelRaises",
    "kernel-signature": "WrongSignature",
    "kernel-allocates": "Allocates",
}


@pytest.fixture
def plugins(monkeypatch):
    """The failing observers of tests/data/hostile_plugin.py registered as plugins (and a
    module that exits on import), on a fresh observer registry."""
    monkeypatch.syspath_prepend(str(DATA))
    extra = [EntryPoint(n, f"hostile_plugin:{t}", "robotfb.observers") for n, t in PLUGINS.items()]
    extra.append(EntryPoint("exits", "hostile_plugin_exit:Thing", "robotfb.observers"))
    _fresh(monkeypatch, "observers", extra)


def _fresh(monkeypatch, kind: str, extra: list[EntryPoint]) -> registry.Registry:
    old = getattr(registry, kind)
    real = registry.entry_points

    def eps(group: str):
        return [*real(group=group), *(extra if group == old.group else [])]

    monkeypatch.setattr(registry, "entry_points", eps)
    reg = registry.Registry(old.kind, old.group)
    monkeypatch.setattr(registry, kind, reg)
    return reg


@pytest.mark.parametrize(
    ("name", "exit", "when", "reason"),
    [
        ("ctor-raises", 2, "while the run was built", "ZeroDivisionError: the plugin divided"),
        ("step-raises", 1, "during the run", "KeyError: 'no such joint'"),
        ("kernel-raises", 1, "during the run", "ValueError: kernel refused the reading"),
        ("kernel-signature", 1, "during the run", "TypeError: too many arguments"),
        ("kernel-allocates", 1, "during the run", "TypingError: No implementation of function"),
    ],
)
def test_a_failing_plugin_is_named(plugins, name, exit, when, reason):
    err = run(["simulate", *SHORT, "-o", name], exit, f"observer plugin {name!r}").stderr
    assert f"(entry point {name} = hostile_plugin:{PLUGINS[name]} of package ?)" in err
    assert f"failed {when}: {reason}" in err
    assert len(err.splitlines()) == 1


def test_debug_shows_the_plugins_traceback(plugins):
    from typer.testing import CliRunner

    from robotfb.cli import app

    r = CliRunner().invoke(app, ["--debug", "simulate", *SHORT, "-o", "step-raises"])
    assert r.exit_code == 1
    assert "Traceback" in r.stderr and "hostile_plugin.py" in r.stderr


def test_a_plugin_exiting_on_import_does_not_hide_the_listing(plugins):
    out = run(["observers"], 0).stdout
    assert "model-free" in out and "kalman" in out
    assert "BROKEN: SystemExit: 3" in out
    run(["simulate", *SHORT, "-o", "exits"], 2, "registered but failed to load: SystemExit: 3")


def test_a_plugin_cannot_shadow_a_builtin(monkeypatch):
    monkeypatch.syspath_prepend(str(DATA))
    fake = EntryPoint("model-free", "hostile_plugin:CtorRaises", "robotfb.observers")
    reg = _fresh(monkeypatch, "observers", [fake])
    from robotfb.observers.model_free import ModelFreeObserver

    assert reg.load("model-free") is ModelFreeObserver
    out = run(["observers", "--json"], 0).stdout
    assert "shadowed: 'model-free' is a built-in of robotfb, which is used" in out
    run(["simulate", *SHORT], 0, "completed")  # the built-in, not the raising plugin


def test_two_plugins_of_one_name_are_refused(monkeypatch):
    monkeypatch.syspath_prepend(str(DATA))
    twins = [EntryPoint("twin", f"hostile_plugin:{t}", "robotfb.observers")
             for t in ("KernelRaises", "StepRaises")]  # fmt: skip
    reg = _fresh(monkeypatch, "observers", twins)
    assert "twin" in reg.names()
    run(["simulate", *SHORT, "-o", "twin"], 2, "observer 'twin' is registered by two plugins")
    assert run(["observers", "--json"], 0).stdout.count("registered by 2 plugins") == 2


def test_a_plugins_failure_is_its_runs_result_in_a_batch(plugins):
    from robotfb.sim.batch import run_many

    def cfg(name):
        return {"observer": {"name": name}, "simulation": {"duration": 0.02, "engine": "reference"}}

    out = run_many([cfg("step-raises"), cfg("model-free"), cfg("kernel-raises")], workers=1)
    assert isinstance(out[0], PluginError) and "'step-raises'" in str(out[0])
    assert out[1].completed
    assert isinstance(out[2], PluginError) and "'kernel-raises'" in str(out[2])


def test_robotfbs_own_errors_are_not_blamed_on_plugins(plugins):
    """An exception from code outside every plugin passes unchanged (a bug keeps its type)."""
    with pytest.raises(RuntimeError, match="robotfb itself"):
        with registry.blame([object()]):
            raise RuntimeError("robotfb itself")
    assert registry.attribute([], KeyError("x"), "during the run") is None


# -- the library API ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"samples": -5}, ValueError, r"samples must be in 1\.\.10000000 \(got -5\)"),
        ({"samples": 0}, ValueError, "samples must be in"),
        ({"samples": "x"}, TypeError, "samples must be a whole number"),
        ({"samples": 2.5}, TypeError, "samples must be a whole number"),
        ({"samples": True}, TypeError, "samples must be a whole number"),
        ({"samples": 10**12}, ValueError, "samples must be in"),
        ({"seed": -1}, ValueError, "seed must be in"),
        ({"effort": float("nan")}, ValueError, "effort must be in 0.01..100"),
        ({"effort": -1.0}, ValueError, "effort must be in"),
        ({"effort": "big"}, TypeError, "effort must be a number"),
    ],
)
def test_check_gains_refuses_bad_arguments(kwargs, error, match):
    from robotfb import check_gains

    with pytest.raises(error, match=match):
        check_gains(None, **kwargs)


def test_compare_takes_one_name_as_one_observer():
    from robotfb import compare

    one = compare({"simulation": {"duration": 0.05}}, "kalman")
    listed = compare({"simulation": {"duration": 0.05}}, ["kalman"])
    assert [r.name for r in one] == [r.name for r in listed] == ["model-free", "kalman"]
    np.testing.assert_array_equal(one[1].result.dqh, listed[1].result.dqh)
    for bad in (5, ["kalman", 3], {"kalman": 1}):
        with pytest.raises(TypeError, match="observers must be a list of observer names"):
            compare(None, bad)


@pytest.mark.parametrize("bad", [5, "paper.toml", {"gains": {}}, None])
def test_simulate_batch_takes_a_list(bad):
    from robotfb.sim.batch import simulate_batch

    with pytest.raises(TypeError, match="simulate_batch takes a list of runs"):
        simulate_batch(bad)


def test_simulate_batch_refuses_a_bad_item():
    from robotfb.sim.batch import simulate_batch

    with pytest.raises(TypeError, match="a run is a dict, a RunConfig, a TOML path or None"):
        simulate_batch([5])


def test_a_plugins_failure_is_its_row_in_compare_and_sweep(plugins, tmp_path):
    out = run(["compare", *SHORT, "-o", "step-raises", "-o", "ctor-raises"], 0)
    text = out.stdout + out.stderr
    assert "model-free" in text
    assert "step-raises: not run: observer plugin 'step-raises'" in text
    assert "ctor-raises: not run: observer plugin 'ctor-raises'" in text
    rows = tmp_path / "rows.csv"
    args = ["sweep", *SHORT, "--vary", "observer.name=step-raises,model-free", "--out", rows]
    text = "".join(run(args, None).__dict__[k] for k in ("stdout", "stderr"))
    assert "observer plugin 'step-raises'" in text
    assert "1 completed" in text and rows.is_file()


CONTROLLERS = {
    "ctl-ctor-raises": "CtorRaises",
    "ctl-kernel-raises": "KernelRaises",
    "ctl-kernel-signature": "WrongSignature",
    "ctl-kernel-allocates": "Allocates",
}


@pytest.fixture
def controller_plugins(monkeypatch):
    """The failing controllers of tests/data/hostile_controller.py registered as plugins."""
    monkeypatch.syspath_prepend(str(DATA))
    extra = [
        EntryPoint(n, f"hostile_controller:{t}", "robotfb.controllers")
        for n, t in CONTROLLERS.items()
    ]
    _fresh(monkeypatch, "controllers", extra)


@pytest.mark.parametrize(
    ("name", "exit", "when", "reason"),
    [
        ("ctl-ctor-raises", 2, "while the run was built", "ZeroDivisionError: the controller"),
        ("ctl-kernel-raises", 1, "during the run", "ValueError: controller kernel refused"),
        ("ctl-kernel-signature", 1, "during the run", "TypeError"),
        ("ctl-kernel-allocates", 1, "during the run", "TypingError"),  # compiled only
    ],
)
def test_a_failing_controller_plugin_is_named(controller_plugins, name, exit, when, reason):
    """--set controller.name=PLUGIN: the failing controller is one line naming it (the
    allocating kernel on the compiled engine, where allocation is refused)."""
    engine = "fast" if name == "ctl-kernel-allocates" else "reference"
    args = ["simulate", "--duration", "0.02", "--set", f'simulation.engine="{engine}"', "--set",
            f"controller.name={name}"]  # fmt: skip
    err = run(args, exit, f"controller plugin {name!r}").stderr
    assert f"(entry point {name} = hostile_controller:{CONTROLLERS[name]} of package ?)" in err
    assert f"failed {when}: {reason}" in err
    assert len(err.splitlines()) == 1
