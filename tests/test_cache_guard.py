"""The numba cache guard: cached machine code goes when a kernel module's source changes."""

from __future__ import annotations

from robotfb import cache_guard


def _fake_package(tmp_path):
    (tmp_path / "sim").mkdir(parents=True)
    (tmp_path / "sim" / "driver.py").write_text("from numba import njit\n")
    (tmp_path / "mod.py").write_text("from numba import njit\n# v1\n")
    (tmp_path / "plain.py").write_text("x = 1\n")  # no compiled code: not watched
    return tmp_path


def _cached(tmp_path):
    c = tmp_path / "__pycache__"
    c.mkdir(exist_ok=True)
    f = c / "mod.f-1.py311.nbi"
    f.write_bytes(b"stale")
    return f


def _check(monkeypatch, pkg):
    monkeypatch.setattr(cache_guard, "PACKAGE", pkg)
    monkeypatch.setattr(cache_guard, "_checked", set())
    monkeypatch.setattr(cache_guard, "_seen", set())
    monkeypatch.delenv("ROBOTFB_NO_CACHE_GUARD", raising=False)
    cache_guard.check_package()


def test_purges_on_change_and_only_then(tmp_path, monkeypatch):
    pkg = _fake_package(tmp_path)
    first = _cached(pkg)
    _check(monkeypatch, pkg)  # no stamp yet: what is cached cannot be trusted
    assert not first.exists()
    assert (pkg / "sim" / "__pycache__" / cache_guard.STAMP).is_file()
    kept = _cached(pkg)
    _check(monkeypatch, pkg)  # same sources: the cache stays
    assert kept.exists()
    (pkg / "plain.py").write_text("x = 2\n")  # not a kernel module
    _check(monkeypatch, pkg)
    assert kept.exists()
    (pkg / "mod.py").write_text("from numba import njit\n# v2\n")  # a kernel module changed
    _check(monkeypatch, pkg)
    assert not kept.exists()


def test_plugin_files_purge_the_driver(tmp_path, monkeypatch):
    pkg = _fake_package(tmp_path / "pkg")
    plugin = tmp_path / "plugin"
    plugin.mkdir()
    (plugin / "obs.py").write_text("# v1\n")
    _check(monkeypatch, pkg)
    drv = pkg / "sim" / "__pycache__" / "driver.run_chunk-70.py311.nbi"
    drv.write_bytes(b"compiled with obs v1")
    cache_guard.check_files([str(plugin / "obs.py")])  # first sight: stamped, and purged
    drv.write_bytes(b"compiled with obs v1")
    monkeypatch.setattr(cache_guard, "_checked", {"package"})
    monkeypatch.setattr(cache_guard, "_seen", set())
    cache_guard.check_files([str(plugin / "obs.py")])  # unchanged: kept
    assert drv.exists()
    (plugin / "obs.py").write_text("# v2\n")
    monkeypatch.setattr(cache_guard, "_checked", {"package"})
    monkeypatch.setattr(cache_guard, "_seen", set())
    cache_guard.check_files([str(plugin / "obs.py")])
    assert not drv.exists()
