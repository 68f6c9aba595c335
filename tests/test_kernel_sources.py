"""The kernel modules a source file is made of (robotfb.kernel_sources): the imports followed
(relative, of a plugin's package, lazy, over lines), the ones not followed (no kernels, numpy),
and the digests that show an edit."""

from __future__ import annotations

import uuid
from pathlib import Path

from robotfb import cache_guard, kernel_sources

SRC = Path(kernel_sources.__file__).resolve().parent


def test_the_stamp_covers_the_imported_kernel_modules_and_nothing_else():
    drv = kernel_sources.closure(SRC / "sim" / "driver.py")
    names = {str(p.relative_to(SRC)) for p in drv}
    assert {"sim/driver.py", "sim/actuator.py", "sim/integrators.py"} <= names
    assert "robots/tree.py" not in names and "observers/high_gain.py" not in names  # arguments
    assert "control/task_space.py" not in names  # the controller's kernels are an argument too
    assert "config.py" not in names  # no kernels
    fam = {
        str(p.relative_to(SRC)) for p in kernel_sources.closure(SRC / "robots" / "tree_family.py")
    }
    assert {"robots/tree.py", "robots/linalg.py"} <= fam


def test_a_relative_import_and_a_plugin_package_are_followed(tmp_path, monkeypatch):
    monkeypatch.setattr(kernel_sources, "SOURCES", dict(kernel_sources.SOURCES))  # left as it was
    top = f"plug_{uuid.uuid4().hex[:8]}"  # a name no other test resolved (resolutions are kept)
    pkg = tmp_path / top
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from .b import f\n@kernel\ndef g(): pass\n")
    (pkg / "b.py").write_text(f"from {top} import c\n@kernel\ndef f(): pass\n")
    (pkg / "c.py").write_text("# njit\n")
    (pkg / "plain.py").write_text("x = 1\n")  # no kernels: not followed
    (pkg / "d.py").write_text("from . import plain\nimport numpy\n@kernel\ndef h(): pass\n")
    (pkg / "e.py").write_text(f"def k():\n    from {top}.b import (\n        f,\n    )\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    got = [p.name for p in kernel_sources.closure((pkg / "a.py").resolve())]
    assert got == ["a.py", "b.py", "c.py"]
    assert [p.name for p in kernel_sources.closure((pkg / "d.py").resolve())] == ["d.py"]
    # a lazy import in parentheses over lines
    assert [p.name for p in kernel_sources.closure((pkg / "e.py").resolve())] == [
        "b.py", "c.py", "e.py"
    ]  # fmt: skip
    before = cache_guard.stamp(pkg / "a.py")
    (pkg / "c.py").write_text("# njit, edited\n")
    kernel_sources.SOURCES.pop(str((pkg / "c.py").resolve()))  # a new process reads it afresh
    assert cache_guard.stamp(pkg / "a.py") != before


def test_changed_names_the_files_edited_or_gone_since_their_digest(tmp_path, monkeypatch):
    import hashlib

    monkeypatch.setattr(kernel_sources, "SOURCES", {})
    a, b = tmp_path / "a.py", tmp_path / "b.py"
    a.write_text("x = 1\n")
    b.write_text("y = 2\n")
    seen = {str(f): kernel_sources.digest(f) for f in (a, b)}
    assert seen[str(a)] == hashlib.sha1(b"x = 1\n").hexdigest()
    assert kernel_sources.changed(seen) == []
    a.write_text("x = 3\n")
    b.unlink()
    assert kernel_sources.changed(seen) == [str(a), str(b)]
    assert kernel_sources.digest(a) == seen[str(a)]  # as this process first read it
