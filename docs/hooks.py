"""MkDocs hook: numbers with one source.

The pages do not type measured numbers; they name where the numbers come from, and this hook
inserts them at build time (a missing file, figure, key or a malformed directive fails the
build):

- ``{{ output NAME }}``: the captured output of an example command, ``docs/outputs/NAME.txt``
  (written by ``benchmarks/docs_outputs.py``), as a code block; ``{{ output NAME "REGEX" }}``:
  its command line and only the lines in which ``REGEX`` is found;
- ``{{ bench FILE }}``: the table of a benchmark's JSON (``benchmarks/FILE``: a list of
  ``{"figure", "value", "target", "note"}`` rows, written by the script that measured them);
- ``{{ bench FILE "FIGURE" }}``: one value of that table;
- ``{{ value FILE TEMPLATE }}``: values of any benchmark JSON in a sentence. ``TEMPLATE`` is
  text with fields ``{EXPR}`` or ``{EXPR:SPEC}``: ``EXPR`` a Python expression over the JSON
  (its top-level keys are names, ``root`` is the whole document), ``SPEC`` a format
  specification (``.3g``, ``.2e``, ``.1%``). Example: ``{{ value results_mujoco.json
  {arms["ur5"]["ratio rk4 (limits off)"]:.2f}x }}``;
- a table, one row per element of a list (or item of a dict) in the JSON::

      {{ table FILE [ROWS]
      | header | ... |
      |---|---:|
      | {EXPR:SPEC} | ... |
      }}

  ``ROWS`` is an expression for the rows (default: the document); the lines after the
  header's rule are the row template, filled once per row with the row's keys as names (and
  ``row``, the row; ``key``, its key in a dict or index in a list; ``root``).

Expressions may use arithmetic, comparisons, subscripts, conditionals, comprehensions, the
functions ``abs min max sum len round sorted any all format int float str log log10 sqrt`` and
a dict's ``values items keys get``; no other attributes or names.
"""

from __future__ import annotations

import ast
import json
import math
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DIRECTIVE = re.compile(r"\{\{\s*(output|bench)\s+([^\s}\"]+)(?:\s+\"([^\"]+)\")?\s*\}\}")
#: ``{{ value FILE TEMPLATE }}`` (the template ends at the first `` }}``)
VALUE = re.compile(r"\{\{\s*value\s+(\S+)\s+(.+?)\s+\}\}")
#: ``{{ table FILE [ROWS]`` ... a line ``}}``
TABLE = re.compile(r"^\{\{\s*table\s+(\S+)(?:[ \t]+(.+?))?[ \t]*\n(.*?)\n\}\}[ \t]*$", re.M | re.S)

try:  # a clean one-line "Error: ..." from mkdocs, not a traceback
    from mkdocs.exceptions import PluginError as _Base
except ImportError:  # pragma: no cover - mkdocs is a dev dependency
    _Base = Exception


class DocsNumberError(_Base):
    """A directive names an output, a file, a figure or a key that no script wrote."""


def output(name: str, pattern: str | None = None) -> str:
    """The captured output ``NAME`` as a fenced code block (with ``pattern``: its command
    line and the lines that contain a match of that regular expression)."""
    path = ROOT / "docs" / "outputs" / f"{name}.txt"
    if not path.is_file():
        raise DocsNumberError(
            f"{{{{ output {name} }}}}: {path} does not exist; run "
            f"`uv run python benchmarks/docs_outputs.py {name}`"
        )
    lines = path.read_text(encoding="utf-8").rstrip("\n").split("\n")
    if pattern is not None:
        kept = [ln for ln in lines[1:] if re.search(pattern, ln)]
        if not kept:
            raise DocsNumberError(f'{{{{ output {name} "{pattern}" }}}}: no line matches')
        lines = lines[:1] + kept
    return "```text\n" + "\n".join(lines) + "\n```"


def load(file: str, directive: str) -> object:
    """The JSON document ``benchmarks/FILE``."""
    path = ROOT / "benchmarks" / file
    if not path.is_file():
        raise DocsNumberError(f"{{{{ {directive} {file} }}}}: {path} does not exist")
    return json.loads(path.read_text(encoding="utf-8"))


def _rows(file: str) -> list[dict]:
    rows = load(file, "bench")
    if not isinstance(rows, list):
        raise DocsNumberError(f"benchmarks/{file}: not a list of figures")
    return rows


def bench(file: str, figure: str | None = None) -> str:
    """A benchmark's table, or one figure's value."""
    rows = _rows(file)
    if figure is not None:
        for r in rows:
            if r.get("figure") == figure:
                return str(r["value"])
        raise DocsNumberError(f'{{{{ bench {file} "{figure}" }}}}: no such figure in {file}')
    out = ["| figure | measured | target | note |", "|---|---|---|---|"]
    for r in rows:
        out.append(
            "| "
            + " | ".join(_cell(r.get(k, "")) for k in ("figure", "value", "target", "note"))
            + " |"
        )
    return "\n".join(out)


def _cell(v: object) -> str:
    return str(v).replace("|", "\\|").replace("\n", " ")


FUNCTIONS = {
    f.__name__: f
    for f in (abs, min, max, sum, len, round, sorted, any, all, format, int, float, str)
}
FUNCTIONS.update(log=math.log, log10=math.log10, sqrt=math.sqrt)
#: the only attributes an expression may use (a dict's)
METHODS = frozenset({"values", "items", "keys", "get"})
_NODES = (
    ast.Expression, ast.Constant, ast.Name, ast.Load, ast.Subscript, ast.Slice, ast.Tuple,
    ast.List, ast.Dict, ast.BinOp, ast.UnaryOp, ast.BoolOp, ast.Compare, ast.IfExp, ast.Call,
    ast.GeneratorExp, ast.ListComp, ast.comprehension, ast.Store, ast.operator, ast.unaryop,
    ast.boolop, ast.cmpop,
)  # fmt: skip


def evaluate(expr: str, names: dict[str, object], where: str) -> object:
    """``expr`` over ``names`` (the restricted expressions of the module's docstring)."""
    try:
        tree = ast.parse(expr.strip(), mode="eval")
    except SyntaxError as exc:
        raise DocsNumberError(f"{where}: {{{expr}}} is not an expression ({exc.msg})") from None
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and node.attr in METHODS:
            continue
        if not isinstance(node, _NODES) or (isinstance(node, ast.Name) and node.id.startswith("_")):
            raise DocsNumberError(f"{where}: {{{expr}}}: {type(node).__name__} not allowed")
    try:
        scope = {**FUNCTIONS, **names, "__builtins__": {}}  # one scope: comprehensions see it
        return eval(compile(tree, where, "eval"), scope)
    except Exception as exc:  # a missing key, a wrong type: the page names what no script wrote
        raise DocsNumberError(f"{where}: {{{expr}}}: {type(exc).__name__}: {exc}") from None


def _scan(text: str, start: int = 0):
    """``(index, char, depth)`` of each character of ``text`` from ``start`` that is outside
    quotes, ``depth`` the brackets open after it."""
    depth, quote = 0, ""
    for k in range(start, len(text)):
        c = text[k]
        if quote:
            quote = "" if c == quote else quote
        elif c in "'\"":
            quote = c
        else:
            if c in "{[(":
                depth += 1
            elif c in "}])":
                depth -= 1
            yield k, c, depth


def _fields(template: str) -> list[tuple[str, str | None]]:
    """``template`` as (literal, None) and (field, "") pieces: a field is ``{...}`` with its
    braces balanced (quotes and brackets inside are skipped)."""
    out, i, n = [], 0, len(template)
    while i < n:
        j = template.find("{", i)
        if j < 0:
            out.append((template[i:], None))
            break
        out.append((template[i:j], None))
        ends = (k for k, c, depth in _scan(template, j) if c in "}])" and depth == 0)
        k = next(ends, -1)
        if k < 0:
            raise DocsNumberError(f"unbalanced braces in {template!r}")
        out.append((template[j + 1 : k], ""))
        i = k + 1
    return out


def _split_spec(field: str) -> tuple[str, str]:
    """``EXPR:SPEC`` at the last ``:`` outside brackets and quotes."""
    cut = max((k for k, c, depth in _scan(field) if c == ":" and depth == 0), default=-1)
    return (field, "") if cut < 0 else (field[:cut], field[cut + 1 :])


def fill(template: str, names: dict[str, object], where: str, escape: bool = False) -> str:
    """``template`` with every field replaced by its formatted value."""
    out = []
    for text, kind in _fields(template):
        if kind is None:
            out.append(text)
            continue
        expr, spec = _split_spec(text)
        value = evaluate(expr, names, where)
        try:
            s = format(value, spec)
        except (TypeError, ValueError) as exc:
            raise DocsNumberError(f"{where}: {{{text}}}: {exc}") from None
        out.append(_cell(s) if escape else s)
    return "".join(out)


def _names(doc: object, **extra: object) -> dict[str, object]:
    own = {k: v for k, v in doc.items() if k.isidentifier()} if isinstance(doc, dict) else {}
    return {**own, **extra}


def value(file: str, template: str) -> str:
    """``{{ value FILE TEMPLATE }}``."""
    doc = load(file, "value")
    return fill(template, _names(doc, root=doc), f"{{{{ value {file} }}}}")


def table(file: str, rows_expr: str | None, body: str) -> str:
    """``{{ table FILE [ROWS] ... }}``: the header lines as written, the template lines once
    per row."""
    where = f"{{{{ table {file} {rows_expr or ''} }}}}"
    doc = load(file, "table")
    lines = body.split("\n")
    rule = next((k for k, ln in enumerate(lines) if re.fullmatch(r"\|?[\s:|-]+\|?", ln)), None)
    if rule is None or rule == len(lines) - 1:
        raise DocsNumberError(f"{where}: needs a header, its |---| rule and a row template")
    rows = evaluate(rows_expr, _names(doc, root=doc), where) if rows_expr else doc
    if isinstance(rows, dict):
        items = list(rows.items())
    elif isinstance(rows, list):
        items = list(enumerate(rows))
    else:
        raise DocsNumberError(f"{where}: the rows are a {type(rows).__name__}, not a list")
    if not items:
        raise DocsNumberError(f"{where}: no rows")
    out = lines[: rule + 1]
    for key, row in items:
        names = _names(row, row=row, key=key, root=doc)
        out.extend(fill(t, names, where, escape=True) for t in lines[rule + 1 :])
    return "\n".join(out)


def expand(markdown: str) -> str:
    """Every directive of a page replaced by what it names."""

    def sub(m: re.Match) -> str:
        kind, arg, extra = m.group(1), m.group(2), m.group(3)
        text = output(arg, extra) if kind == "output" else bench(arg, extra)
        start = markdown.rfind("\n", 0, m.start()) + 1
        indent = markdown[start : m.start()]  # a block inside a list item keeps its indent
        return text.replace("\n", "\n" + indent) if indent.isspace() else text

    markdown = TABLE.sub(lambda m: table(m.group(1), m.group(2), m.group(3)), markdown)
    markdown = VALUE.sub(lambda m: value(m.group(1), m.group(2)), markdown)
    return DIRECTIVE.sub(sub, markdown)


def on_page_markdown(markdown: str, **kwargs: object) -> str:  # the MkDocs hook
    return expand(markdown)
