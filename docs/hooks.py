"""MkDocs hook: numbers with one source.

The pages do not type measured numbers; they name where the numbers come from, and this hook
inserts them at build time (a missing file or figure fails the build):

- ``{{ output NAME }}``: the captured output of an example command, ``docs/outputs/NAME.txt``
  (written by ``benchmarks/docs_outputs.py``), as a code block;
- ``{{ bench FILE }}``: the table of a benchmark's JSON (``benchmarks/FILE``: a list of
  ``{"figure", "value", "target", "note"}`` rows, written by the script that measured them);
- ``{{ bench FILE "FIGURE" }}``: one value of that table.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DIRECTIVE = re.compile(r"\{\{\s*(output|bench)\s+([^\s}\"]+)(?:\s+\"([^\"]+)\")?\s*\}\}")


try:  # a clean one-line "Error: ..." from mkdocs, not a traceback
    from mkdocs.exceptions import PluginError as _Base
except ImportError:  # pragma: no cover - mkdocs is a dev dependency
    _Base = Exception


class DocsNumberError(_Base):
    """A directive names an output or a figure that no script wrote."""


def output(name: str) -> str:
    """The captured output ``NAME`` as a fenced code block."""
    path = ROOT / "docs" / "outputs" / f"{name}.txt"
    if not path.is_file():
        raise DocsNumberError(
            f"{{{{ output {name} }}}}: {path} does not exist; run "
            f"`uv run python benchmarks/docs_outputs.py {name}`"
        )
    return "```text\n" + path.read_text(encoding="utf-8").rstrip("\n") + "\n```"


def _rows(file: str) -> list[dict]:
    path = ROOT / "benchmarks" / file
    if not path.is_file():
        raise DocsNumberError(f"{{{{ bench {file} }}}}: {path} does not exist")
    rows = json.loads(path.read_text(encoding="utf-8"))
    if not isinstance(rows, list):
        raise DocsNumberError(f"{path}: not a list of figures")
    return rows


def bench(file: str, figure: str | None = None) -> str:
    """A benchmark's table, or one figure's value."""
    rows = _rows(file)
    if figure is not None:
        for r in rows:
            if r.get("figure") == figure:
                return str(r["value"])
        raise DocsNumberError(f'{{{{ bench {file} "{figure}" }}}}: no such figure in {file}')
    cell = lambda v: str(v).replace("|", "\\|").replace("\n", " ")
    out = ["| figure | measured | target | note |", "|---|---|---|---|"]
    for r in rows:
        out.append(
            "| "
            + " | ".join(cell(r.get(k, "")) for k in ("figure", "value", "target", "note"))
            + " |"
        )
    return "\n".join(out)


def expand(markdown: str) -> str:
    """Every directive of a page replaced by what it names."""

    def sub(m: re.Match) -> str:
        kind, arg, figure = m.group(1), m.group(2), m.group(3)
        return output(arg) if kind == "output" else bench(arg, figure)

    return DIRECTIVE.sub(sub, markdown)


def on_page_markdown(markdown: str, **kwargs: object) -> str:  # the MkDocs hook
    return expand(markdown)
