"""The content-keyed numba cache (robotfb.cache_guard): an edit of one module recompiles the
kernels and the drivers made of it, and nothing else."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import uuid
from pathlib import Path

import pytest
from numba import typeof, types
from numba.core import caching

from robotfb import cache_guard
from robotfb.sim import driver

SRC = Path(cache_guard.__file__).resolve().parent

# Two observers in a package of their own (as a plugin's), run on planar2 by a new process
# with its own numba cache; numba's "numba:compile" event names every function compiled (a
# function loaded from the cache fires none).
OBSERVER = """
from collections import namedtuple
from pydantic import BaseModel, ConfigDict
from robotfb.kernels import ObserverKernels, kernel
from robotfb.observers.base import KernelObserver, init_at_reading

P = namedtuple("P", "dt")
SCALE = {scale}  # {nonce}


@kernel
def step(P, st, inp, qh, qhd, work):
    for i in range(inp.q.size):
        qh[i] = inp.q[i]
        qhd[i] = SCALE * inp.dq_true[i]


class Opts(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Obs(KernelObserver):
    description = "a scaled true velocity (test)"
    Options = Opts
    inputs = frozenset({{"true_velocity"}})
    kernels = ObserverKernels(init_at_reading, step)

    def __init__(self, options=None, context=None, **kw):
        self._setup(context, options, kw)
        self.name = "{name}"
        self.params = P(self.dt)
        self.state_size = 0

    def describe(self):
        return {{"scale": SCALE}}
"""

RUN = r"""
import json, sys
from importlib.metadata import EntryPoint
from numba.core import event
from robotfb import registry, simulate
eps = registry.observers._entry_points()
for name in ("obs_a", "obs_b"):
    eps[name] = EntryPoint(name, f"testobs.{name}:Obs", "robotfb.observers")
compiled = []
class Recorder(event.Listener):
    def on_start(self, ev):
        pass
    def on_end(self, ev):
        f = ev.data["dispatcher"].py_func
        if f.__module__.startswith(("robotfb", "testobs")):  # (numba's own: never cached)
            compiled.append(f"{f.__module__}.{f.__qualname__}")
event.register("numba:compile", Recorder())
out = {}
for name in ("obs_a", "obs_b"):
    k = len(compiled)
    res = simulate({"robot": {"name": "planar2"}, "observer": {"name": name},
                    "simulation": {"duration": 0.2}})
    out[name] = {"compiled": compiled[k:], "tau": res.tau.tolist()}
print(json.dumps(out))
"""


def _write_observer(pkg: Path, name: str, scale: float, nonce: str) -> None:
    text = OBSERVER.format(scale=scale, nonce=nonce, name=name)
    (pkg / f"{name}.py").write_text(textwrap.dedent(text))


def _run(tmp: Path) -> dict:
    env = dict(
        os.environ,
        NUMBA_CACHE_DIR=str(tmp / "cache"),
        ROBOTFB_BIND_KERNELS="1",  # the bound driver (robotfb.sim.driver.bind)
        PYTHONPATH=os.pathsep.join([str(tmp), os.environ.get("PYTHONPATH", "")]),
    )
    out = subprocess.run(
        [sys.executable, "-c", RUN], env=env, capture_output=True, text=True, timeout=900
    )
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def _driver_files(tmp: Path) -> tuple[list[Path], list[Path]]:
    cache = tmp / "cache"
    return sorted(cache.rglob("driver.run_chunk-*.nbi")), sorted(
        cache.rglob("driver.run_chunk-*.nbc")
    )


def test_an_edited_observer_recompiles_its_own_kernel_only(tmp_path):
    pkg = tmp_path / "testobs"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    nonce = uuid.uuid4().hex  # sources no cache has seen
    _write_observer(pkg, "obs_a", 1.0, nonce)
    _write_observer(pkg, "obs_b", 1.0, nonce)
    first = _run(tmp_path)
    assert "robotfb.sim.driver.run_chunk" in first["obs_a"]["compiled"]  # a new cache
    assert any(f.startswith("robotfb.robots.planar2.") for f in first["obs_a"]["compiled"])
    # the second observer: its own kernels only (its record is packed: the same driver)
    got = set(first["obs_b"]["compiled"])
    assert "testobs.obs_b.step" in got, got
    assert got <= {"robotfb.kernels._pack", "robotfb.kernels._trampoline5", "testobs.obs_b.step"}
    assert first["obs_a"]["tau"] == first["obs_b"]["tau"]  # the same observer twice

    _write_observer(pkg, "obs_a", 0.5, nonce)  # one observer's module edited
    second = _run(tmp_path)
    # its kernel and trampoline only: the driver holds none of its code
    got = set(second["obs_a"]["compiled"])
    assert "testobs.obs_a.step" in got, got
    assert got <= {"robotfb.kernels._pack", "robotfb.kernels._trampoline5", "testobs.obs_a.step"}
    assert second["obs_b"]["compiled"] == []  # its driver and kernels: loaded from the cache
    assert second["obs_b"]["tau"] == first["obs_b"]["tau"]
    assert second["obs_a"]["tau"] != first["obs_a"]["tau"]  # the edit is in the result
    index, data = _driver_files(tmp_path)
    assert len(index) == 1 and len(data) == 1  # one driver for both observers
    steps = sorted((tmp_path / "cache").rglob("obs_a.step-*.nbc"))
    assert len(steps) == 1  # the stale obs_a kernel's data file is gone

    third = _run(tmp_path)  # nothing edited: nothing compiled
    assert third["obs_a"]["compiled"] == [] and third["obs_b"]["compiled"] == []
    assert third["obs_a"]["tau"] == second["obs_a"]["tau"]


def test_an_index_key_is_plain_and_names_kernels_by_their_identifier():
    sig = (types.float64[::1], typeof(driver.run_chunk), types.UniTuple(types.int64, 2))
    key = cache_guard.plain(sig)
    assert "robotfb-kernel:robotfb.sim.driver.run_chunk@" in json.dumps(key)
    assert "0x" not in json.dumps(key)  # nothing drawn in this process (no address)
    assert key == cache_guard.plain(tuple(sig)) and key != cache_guard.plain(sig[:2])
    assert not cache_guard.stale(key)


def test_a_key_of_a_kernel_since_edited_is_stale():
    uid = cache_guard.identifier(driver.run_chunk.py_func)
    name, _, digest = uid[len(cache_guard.PREFIX) :].rpartition("@")
    assert cache_guard.LIVE[name] == digest
    old = ("t", (("kernel", f"{cache_guard.PREFIX}{name}@{'0' * 16}"),))
    assert cache_guard.stale(old)
    other = ("t", (("kernel", f"{cache_guard.PREFIX}robotfb.not_imported.k@{'0' * 16}"),))
    assert not cache_guard.stale(other)  # a module this process has not imported: kept
    gone = ("t", (("kernel", f"{cache_guard.PREFIX}uninstalled_plugin_x.obs.step@{'0' * 16}"),))
    assert cache_guard.stale(gone)  # a plugin no longer installed: dropped


@pytest.mark.parametrize("mod", ["robotfb.sim.driver", "robotfb.robots.tree"])
def test_every_kernel_has_a_content_keyed_cache(mod):
    import importlib

    m = importlib.import_module(mod)
    ks = [v for v in vars(m).values() if hasattr(v, "py_func") and v.py_func.__module__ == mod]
    assert ks
    for k in ks:
        assert isinstance(k._cache, cache_guard.KernelCache), k
        assert str(k._uuid).startswith(cache_guard.PREFIX + mod)


def _index(tmp_path, stamp="s1"):
    return cache_guard._Index(
        cache_path=str(tmp_path),
        filename_base="k.f-1.py311",
        source_stamp=(cache_guard.LAYOUT, stamp),
    )


def _data_files(tmp_path):
    return sorted(p.name for p in tmp_path.glob("*.nbc"))


def test_writing_an_index_drops_stale_entries_and_their_data_files(tmp_path, monkeypatch):
    uid = cache_guard.identifier(driver.run_chunk.py_func)
    name = uid[len(cache_guard.PREFIX) :].rpartition("@")[0]
    live = ("sig", (("kernel", uid),))
    old = ("sig", (("kernel", f"{cache_guard.PREFIX}{name}@{'0' * 16}"),))
    other = ("sig", (("kernel", f"{cache_guard.PREFIX}robotfb.not_imported.k@{'0' * 16}"),))
    ix = _index(tmp_path)
    with monkeypatch.context() as m:  # a process of the old sources writes its entry
        m.setitem(cache_guard.LIVE, name, "0" * 16)
        ix.save(old, b"old")
    assert ix.load(old) == b"old"
    old_file = _data_files(tmp_path)
    assert old_file == [f"k.f-1.py311.{cache_guard._key_digest(old)}.nbc"]
    ix.save(other, b"other")  # the index is written: the stale entry and its data file go
    assert _data_files(tmp_path) == [f"k.f-1.py311.{cache_guard._key_digest(other)}.nbc"]
    ix.save(live, b"new")
    assert ix.load(live) == b"new" and ix.load(other) == b"other" and ix.load(old) is None
    assert len(_data_files(tmp_path)) == 2
    fresh = _index(tmp_path, "s2")  # the sources changed: nothing of the old index is read,
    assert fresh.load(live) is None  # and its files go when it is written
    fresh.save(live, b"newer")
    assert _data_files(tmp_path) == [f"k.f-1.py311.{cache_guard._key_digest(live)}.nbc"]
    assert fresh.load(live) == b"newer"


def _writer(path: str, who: int, keys: int) -> None:
    ix = _index(Path(path))
    for k in range(keys):
        ix.save(("sig", f"writer{who}", k), f"code of writer{who} key {k}".encode() * 50)


def test_concurrent_writers_keep_every_entry_and_never_mix_up_data(tmp_path):
    """Processes adding entries to one index at once (the suite's workers, the compile helper
    next to its run): numba's own index numbers a new entry with the first free number and
    writes the index and the data file one after the other, so an entry could name a file
    another process then filled with another signature's code (a segfault when called)."""
    import multiprocessing as mp

    ctx = mp.get_context("fork")
    procs = [ctx.Process(target=_writer, args=(str(tmp_path), w, 30)) for w in range(4)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(60)
        assert p.exitcode == 0
    ix = _index(tmp_path)
    index = ix._load_index()
    assert len(index) == 4 * 30  # no writer's entry lost
    for w in range(4):
        for k in range(30):
            assert ix.load(("sig", f"writer{w}", k)) == f"code of writer{w} key {k}".encode() * 50
    assert len(_data_files(tmp_path)) == 4 * 30  # and no orphan


def test_a_data_file_that_holds_another_key_is_never_used(tmp_path, capsys):
    ix = _index(tmp_path)
    ix.save(("sig", "a"), b"code for a")
    ix.save(("sig", "b"), b"code for b")
    index = ix._load_index()
    index[("sig", "b")] = index[("sig", "a")]  # an index naming a's file for b
    ix._save_index(index)
    assert ix.load(("sig", "a")) == b"code for a"
    assert ix.load(("sig", "b")) is None
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "does not hold the entry its index names" in err
    assert str(tmp_path) in err
    with open(tmp_path / index[("sig", "a")], "wb") as f:  # numba's layout: the data alone
        f.write(caching.dumps(b"code for a"))
    assert ix.load(("sig", "a")) is None
    ix.save(("sig", "b"), b"code for b")  # rewritten: used again
    assert ix.load(("sig", "b")) == b"code for b"


def test_an_unreadable_index_is_an_empty_one(tmp_path):
    import pickle

    import numba

    ix = _index(tmp_path)
    with open(tmp_path / "k.f-1.py311.nbi", "wb") as f:
        pickle.dump(numba.__version__, f)
        f.write(b"not a pickle")  # (or one naming a function since removed)
    assert ix.load(("any",)) is None
    ix.save(("any",), b"x")
    assert ix.load(("any",)) == b"x"


# ----------------------------------------------------------------------------------------------
# The cache cannot lie: constants computed at import, corrupt and unwritable caches (issue 25).
# In this process: a module of one kernel imported afresh from a file stands for a new process
# (numba's cache directory and the module's constants are read when it is imported).

KMOD = """
import os
from robotfb.kernels import kernel
SCALE = float(os.environ.get("RFB_SCALE", "1.0"))  # a constant the source does not show


@kernel
def f(x):
    return SCALE * x
"""


def _kmod(tmp: Path) -> Path:
    path = tmp / "kmod.py"
    path.write_text(KMOD + f"# {uuid.uuid4().hex}\n")  # sources no cache has seen
    return path


def _import(path: Path, monkeypatch, cache: Path):
    """The kernel of ``path`` as a new process would see it, with numba's cache in ``cache``;
    returns (f(2.0), compiled: 1 when compiled, 0 when loaded from the cache)."""
    import importlib.util

    import numba

    monkeypatch.setattr(numba.config, "CACHE_DIR", str(cache))
    name = f"kmod_{uuid.uuid4().hex[:8]}"
    for k in [k for k, m in sys.modules.items() if getattr(m, "__file__", None) == str(path)]:
        del sys.modules[k]  # (one module per file: the stamp reads the module's constants)
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    v = mod.f(2.0)
    return v, sum(mod.f.stats.cache_misses.values())


def test_a_constant_computed_at_import_is_part_of_the_key(tmp_path, monkeypatch):
    path, cache = _kmod(tmp_path), tmp_path / "cache"
    monkeypatch.setenv("RFB_SCALE", "1.0")
    assert _import(path, monkeypatch, cache) == (2.0, 1)
    assert _import(path, monkeypatch, cache) == (2.0, 0)  # loaded
    monkeypatch.setenv("RFB_SCALE", "0.5")  # same source, another constant
    assert _import(path, monkeypatch, cache) == (1.0, 1)
    monkeypatch.setenv("RFB_SCALE", "1.0")
    assert _import(path, monkeypatch, cache) == (2.0, 1)  # (one entry per function's stamp)


@pytest.mark.parametrize("damage", ["garbage", "truncated", "empty"])
def test_a_damaged_cache_entry_is_compiled_afresh_with_one_warning(
    tmp_path, monkeypatch, capsys, damage
):
    path, cache = _kmod(tmp_path), tmp_path / "cache"
    assert _import(path, monkeypatch, cache) == (2.0, 1)
    data = sorted(cache.rglob("kmod.f-*.nbc"))
    assert len(data) == 1
    blob = data[0].read_bytes()
    data[0].write_bytes(
        {"garbage": b"\x80\x04not a pickle" * 50, "truncated": blob[: len(blob) // 2],
         "empty": b""}[damage]
    )  # fmt: skip
    capsys.readouterr()
    assert _import(path, monkeypatch, cache) == (2.0, 1)
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("robotfb: warning: ignored an unreadable")
    assert ".f in " in lines[0] and str(cache) in lines[0]
    assert _import(path, monkeypatch, cache) == (2.0, 0)  # rewritten: loaded
    assert capsys.readouterr().err == ""


def test_an_unwritable_cache_is_bypassed_with_one_warning(tmp_path, monkeypatch, capsys):
    path = _kmod(tmp_path)
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    (tmp_path / "__pycache__").write_text("")  # no cache next to the source either
    monkeypatch.setenv("HOME", str(blocker))  # nor in the user's (root may write anywhere)
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    capsys.readouterr()
    assert _import(path, monkeypatch, blocker / "cache") == (2.0, 1)  # compiled in memory
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "in memory only" in lines[0], lines
    assert "no writable compiled-code cache for kmod_" in lines[0]


def test_a_cache_that_fails_on_writing_is_bypassed_with_one_warning(tmp_path, monkeypatch, capsys):
    import shutil

    from numba.core import caching

    path, cache = _kmod(tmp_path), tmp_path / "cache"
    real = caching.IndexDataCacheFile._save_data

    def full_disk(self, name, data):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(caching.IndexDataCacheFile, "_save_data", full_disk)
    capsys.readouterr()
    assert _import(path, monkeypatch, cache) == (2.0, 1)
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "could not write the compiled-code cache" in lines[0], lines
    assert "No space left" in lines[0]
    monkeypatch.setattr(caching.IndexDataCacheFile, "_save_data", real)
    shutil.rmtree(cache)  # (the index names a data file that was never written)
    assert _import(path, monkeypatch, cache) == (2.0, 1)
    assert _import(path, monkeypatch, cache) == (2.0, 0)


def test_version_of_a_package_by_its_distribution_or_the_full_map(monkeypatch):
    """A kernel module's version is its same-named distribution's (found without reading every
    installed distribution's file list); a package whose distribution has another name falls
    back to that list (:func:`cache_guard._versions`)."""
    from importlib import metadata

    import robotfb.sim.driver as d

    got = cache_guard.version_of(Path(d.__file__).resolve())
    assert got == f"robotfb=={metadata.version('robotfb')}"
    cache_guard._package_version.cache_clear()
    monkeypatch.setattr(cache_guard, "_versions", lambda: {"no_such_pkg_xyz": "dist-a==1.2"})
    try:
        assert cache_guard._package_version("no_such_pkg_xyz") == "dist-a==1.2"
        assert cache_guard._package_version("no_such_pkg_abc") == ""
    finally:
        cache_guard._package_version.cache_clear()


def _in_a_new_process(tmp: Path, code: str) -> object:
    """The JSON that ``code`` prints, run by a new process with modules of ``tmp`` on its path
    and its numba cache in ``tmp / "cache"``."""
    env = dict(
        os.environ,
        NUMBA_CACHE_DIR=str(tmp / "cache"),
        PYTHONPATH=os.pathsep.join([str(tmp), os.environ.get("PYTHONPATH", "")]),
    )
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0, out.stderr[-2000:]
    return json.loads(out.stdout)


# A record defined in a module the reading kernel does not import: its fields' order is in the
# key (numba reads a field by its position; the class name and the field types alone match).
RECORD = 'from collections import namedtuple\nR = namedtuple("R", "{fields}")\n'
READER = """
from robotfb.kernels import kernel


@kernel
def second(r):
    return r.b
"""
READ = "import json, rec, reader; print(json.dumps(reader.second(rec.R(1.0, 2.0))))"


def test_a_record_whose_fields_were_reordered_is_another_key(tmp_path):
    sig = cache_guard.plain
    from collections import namedtuple

    ab, ba = namedtuple("R", "a b"), namedtuple("R", "b a")
    assert sig(typeof(ab(1.0, 2.0))) != sig(typeof(ba(1.0, 2.0)))
    (tmp_path / "reader.py").write_text(READER)
    got = []
    for fields in ("a b", "b a"):  # the same class name and field types, the order swapped
        (tmp_path / "rec.py").write_text(RECORD.format(fields=fields))
        got.append(_in_a_new_process(tmp_path, READ))
    assert got == [2.0, 1.0]  # R(1, 2).b: 2 with fields "a b", 1 with "b a"
    assert len(list((tmp_path / "cache").rglob("reader.second-*.nbc"))) == 2


# What a kernel is compiled from beyond kernel modules: a numba helper module (@overload,
# register_jitable) it calls, and an enumeration imported from a module without numba.
HELPER = (
    "from numba.extending import register_jitable\n\n\n"
    "@register_jitable\ndef g(x):\n    return {k} * x\n"
)
MODES = "import enum\n\n\nclass Mode(enum.IntEnum):\n    A = {k}\n"
USER = """
from helper import g
from modes import Mode
from robotfb.kernels import kernel


@kernel
def f(x):
    return g(x) + Mode.A
"""
USE = "import json, user; print(json.dumps(int(user.f(1))))"


def test_a_numba_helper_and_an_enumeration_are_part_of_the_stamp(tmp_path):
    (tmp_path / "user.py").write_text(USER)
    got = []
    for helper, mode in ((2, 10), (3, 10), (3, 20)):  # edit the helper, then the enumeration
        (tmp_path / "helper.py").write_text(HELPER.format(k=helper))
        (tmp_path / "modes.py").write_text(MODES.format(k=mode))
        got.append(_in_a_new_process(tmp_path, USE))
    assert got == [12, 13, 23]
