"""How the tests are organised: tests/README.md maps every module of src/robotfb to the test
modules that import it, or, for a module no test imports, to those that import a module which
imports it ("via"). This test derives that map from the sources and checks the README's table
against it: every module is covered, and the table is current.

``uv run python tests/test_layout.py`` prints the rows the table must hold (paste them between
the README's markers after adding, moving or removing a module or a test's import).
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SRC = ROOT / "src"
README = ROOT / "tests" / "README.md"
BEGIN, END = "<!-- modules: begin -->", "<!-- modules: end -->"


def _modules() -> dict[str, Path]:
    out = {}
    for f in sorted((SRC / "robotfb").rglob("*.py")):
        parts = f.relative_to(SRC).with_suffix("").parts
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = f
    return out


def _imports(path: Path, known: dict[str, Path]) -> set[str]:
    """The modules of ``known`` that ``path`` imports, anywhere in it (lazy imports too); an
    import of ``a.b.c`` imports the packages ``a`` and ``a.b`` too."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            names.add(node.module)
            names |= {f"{node.module}.{a.name}" for a in node.names}
    full = set()
    for n in names:
        parts = n.split(".")
        full |= {".".join(parts[:i]) for i in range(1, len(parts) + 1)}
    return {n for n in full if n in known}


def _top_level(body: list[ast.stmt]) -> list[ast.stmt]:
    """The statements that run when the module is imported: the body, with the branches of
    ``if``/``try`` at module level, but not those under ``if TYPE_CHECKING``."""
    out: list[ast.stmt] = []
    for node in body:
        if isinstance(node, ast.If):
            if "TYPE_CHECKING" not in ast.unparse(node.test):
                out += _top_level(node.body) + _top_level(node.orelse)
        elif isinstance(node, ast.Try):
            handlers = [s for h in node.handlers for s in h.body]
            out += _top_level(node.body + handlers + node.orelse + node.finalbody)
        else:
            out.append(node)
    return out


def import_graph() -> dict[str, set[str]]:
    """Each module of src/robotfb and the modules its import runs: its module-level imports
    (not those in functions or under ``if TYPE_CHECKING``) and, as Python does, the packages
    above each module imported (``import a.b.c`` runs ``a`` and ``a.b`` first)."""
    mods = _modules()
    graph = {}
    for name, path in mods.items():
        names: set[str] = set()
        for node in _top_level(ast.parse(path.read_text(encoding="utf-8")).body):
            if isinstance(node, ast.Import):
                names |= {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
                names.add(node.module)
                names |= {f"{node.module}.{a.name}" for a in node.names}
        full = {".".join(n.split(".")[:i]) for n in names for i in range(1, n.count(".") + 2)}
        graph[name] = {n for n in full if n in mods} - {name}
    return graph


def import_circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module of ``graph`` (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    circles = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            part = []
            while not part or part[-1] != v:
                part.append(stack.pop())
            if len(part) > 1:
                circles.append(sorted(part))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return circles


def _test_files() -> list[Path]:
    files = [*sorted((ROOT / "tests").glob("test_*.py")), ROOT / "tests" / "conftest.py"]
    return files + sorted(ROOT.glob("plugins/*/tests/test_*.py"))


def _label(f: Path) -> str:
    return str(f.relative_to(ROOT)).removeprefix("tests/")


def expected_rows() -> list[str]:
    """The table's rows, ``| module | tests |``, for every module of src/robotfb: the test
    modules that import it, or else the nearest chain of modules importing it that starts at
    a module some test imports (``via a > b``) and the tests that import that module."""
    mods = _modules()
    by_test = {_label(t): _imports(t, mods) for t in _test_files()}
    importers: dict[str, set[str]] = {m: set() for m in mods}
    for n, f in mods.items():
        for m in _imports(f, mods) - {n}:
            importers[m].add(n)
    rows = []
    for m in mods:
        direct = sorted(t for t, got in by_test.items() if m in got)
        if direct:
            rows.append(f"| `{m}` | {', '.join(direct)} |")
            continue
        chain: dict[str, list[str]] = {m: []}  # breadth first up the importers
        frontier, found = [m], None
        while frontier and found is None:
            nxt = []
            for x in frontier:
                for n in sorted(importers[x]):
                    if n not in chain:
                        chain[n] = [*chain[x], x]
                        nxt.append(n)
            hits = sorted(n for n in nxt if any(n in got for got in by_test.values()))
            found = hits[0] if hits else None
            frontier = nxt
        if found is None:
            rows.append(f"| `{m}` | **none** |")
            continue
        path = " > ".join(f"`{x}`" for x in [found, *reversed(chain[found][1:])])
        tests = sorted(t for t, got in by_test.items() if found in got)
        rows.append(f"| `{m}` | via {path}: {', '.join(tests)} |")
    return rows


def _table(text: str) -> list[str]:
    body = text.split(BEGIN, 1)[1].split(END, 1)[0]
    return [line for line in body.strip().splitlines() if line.startswith("| `")]


def test_every_module_is_covered_by_a_test_module():
    uncovered = [r for r in expected_rows() if r.endswith("**none** |")]
    assert not uncovered, "\n".join(uncovered)


def test_the_readme_table_is_current():
    got = _table(README.read_text(encoding="utf-8"))
    want = expected_rows()
    assert got == want, "tests/README.md is out of date; expected rows:\n" + "\n".join(want)


def test_no_import_circle():
    """No two modules of src/robotfb import each other, directly or around a circle, when
    imported (the lazy facades, robotfb's ``__getattr__`` and robotfb.cli's, import inside
    functions, which do not count)."""
    assert import_circles(import_graph()) == []


def test_the_circle_check_sees_a_circle(tmp_path, monkeypatch):
    """The positive control: a circle through a package's ``__init__`` and a direct one are
    found; imports in a function or under TYPE_CHECKING are not edges."""
    pkg = tmp_path / "src" / "robotfb"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("def __getattr__(n):\n    from robotfb import a\n")
    (pkg / "sub" / "__init__.py").write_text("from robotfb.sub import x\n")
    (pkg / "sub" / "x.py").write_text("from robotfb.a import f\n")
    (pkg / "a.py").write_text("try:\n    import robotfb.b\nexcept ImportError:\n    pass\n")
    (pkg / "b.py").write_text("from robotfb import a\n")
    (pkg / "c.py").write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import robotfb.a\n"
        "def f():\n    import robotfb.a\n"
    )
    monkeypatch.setattr(sys.modules[__name__], "SRC", tmp_path / "src")
    graph = import_graph()
    assert graph["robotfb.c"] == set() and graph["robotfb.sub.x"] == {"robotfb", "robotfb.a"}
    assert import_circles(graph) == [["robotfb.a", "robotfb.b"]]
    (pkg / "a.py").write_text("import robotfb.sub.x\n")
    assert import_circles(import_graph()) == [["robotfb.a", "robotfb.sub", "robotfb.sub.x"]]


def test_the_check_sees_a_missing_module(tmp_path, monkeypatch):
    """The positive control: a module no test imports is reported."""
    pkg = tmp_path / "src" / "robotfb"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "lonely.py").write_text("x = 1\n")
    (tmp_path / "tests").mkdir()
    (tmp_path / "tests" / "conftest.py").write_text("import robotfb\n")
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    monkeypatch.setattr(sys.modules[__name__], "SRC", tmp_path / "src")
    (pkg / "b.py").write_text("def f():\n    from robotfb import c\n")
    (pkg / "c.py").write_text("x = 2\n")
    (tmp_path / "tests" / "test_b.py").write_text("from robotfb.b import f\n")
    assert expected_rows() == [
        "| `robotfb` | conftest.py, test_b.py |",
        "| `robotfb.b` | test_b.py |",
        "| `robotfb.c` | via `robotfb.b`: test_b.py |",
        "| `robotfb.lonely` | **none** |",
    ]


if __name__ == "__main__":
    print("\n".join(expected_rows()))
