"""Output formats of ``robotfb compare``: an 80-column table, Markdown, CSV and JSON.

Rows are in a stated order: the paper's ``model-free`` observer (the baseline) first, then the
others in the order asked for (``--all``: alphabetical). Each column has one number format.
The table shows the six headline metrics; Markdown, CSV and JSON carry every metric of
:data:`robotfb.analysis.compare.KEYS` with its standard deviation over the seeds.
"""

from __future__ import annotations

import csv
import io
import math
from typing import Any

from robotfb.analysis.compare import KEYS

#: key, header, unit, number format: the columns of the default table
TABLE_COLS: tuple[tuple[str, str, str, str], ...] = (
    ("rms_abs_e_transient", "RMS |e|", "0-10 s, m", ".2e"),
    ("final_abs_e", "final |e|", "m", ".2e"),
    ("rms_velocity_error", "RMS |ve|", "rad/s", ".2e"),
    ("max_abs_tau", "max |tau|", "N m", ".1f"),
    ("tau_tv_per_s", "TV(tau)/s", "N m/s", ".1f"),
    ("wall_time", "wall", "s", ".3f"),
)
#: every metric: key -> (header, unit, format)
ALL_COLS: dict[str, tuple[str, str, str]] = {
    "rms_abs_e_transient": ("RMS |e| 0-10 s", "m", ".3e"),
    "rms_abs_e_rest": ("RMS |e| after 10 s", "m", ".3e"),
    "final_abs_e": ("final |e|", "m", ".3e"),
    "max_velocity_error": ("max |qh' - q'|", "rad/s", ".3e"),
    "rms_velocity_error": ("RMS |qh' - q'|", "rad/s", ".3e"),
    "max_abs_tau": ("max |tau_i|", "N m", ".2f"),
    "rms_tau": ("RMS |tau|", "N m", ".2f"),
    "tau_tv_per_s": ("TV(tau)/s", "N m/s", ".2f"),
    "wall_time": ("wall time", "s", ".3f"),
}
FORMATS = ("table", "markdown", "csv", "json")
ORDER_NOTE = "rows: model-free (the paper's observer, the baseline) first, then as asked"


def _num(v: float, spec: str) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if isinstance(v, float) and math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return format(v, spec)


def label(summary: dict[str, Any]) -> str:
    """A row's name: its observer, or ``controller / observer`` across controllers."""
    c = summary.get("controller")
    return summary["observer"] if c is None else f"{c} / {summary['observer']}"


def two_way(summaries: list[dict[str, Any]], key: str | None = None) -> str:
    """A controllers x observers matrix of one metric (default: RMS |e| after 10 s, or 0-10 s
    for shorter runs; rows in the order of ``summaries``, the paper's controller first), or ""
    when fewer than two controllers and two observers."""
    if key is None:
        rest = [s.get("rms_abs_e_rest") for s in summaries]
        has_rest = any(isinstance(v, float) and math.isfinite(v) for v in rest)
        key = "rms_abs_e_rest" if has_rest else "rms_abs_e_transient"
    ctl = list(dict.fromkeys(s.get("controller") for s in summaries))
    obs = list(dict.fromkeys(s["observer"] for s in summaries))
    if None in ctl or len(ctl) < 2 or len(obs) < 2:
        return ""
    head, unit, fmt = ALL_COLS[key]
    cell = {(s["controller"], s["observer"]): s for s in summaries}
    w0 = max(len("controller"), *(len(c) for c in ctl))
    ws = [max(len(o), 9) for o in obs]
    out = [f"{head} [{unit}], controllers x observers"]
    out.append(
        "controller".ljust(w0) + "".join("  " + o.rjust(w) for o, w in zip(obs, ws, strict=True))
    )
    out.append("-" * len(out[-1]))
    for c in ctl:
        vals = []
        for o, w in zip(obs, ws, strict=True):
            s = cell.get((c, o))
            v = "-" if s is None else _num(s[key], fmt) + ("" if _status(s) == "ok" else "*")
            vals.append("  " + v.rjust(w))
        out.append(c.ljust(w0) + "".join(vals))
    return "\n".join(out)


def _status(summary: dict[str, Any]) -> str:
    if summary["error"]:
        return "not run"
    div = summary["diverged"]
    return "ok" if not div else f"stopped ({len(div)}/{summary['seeds']})"


def _notes(summaries: list[dict[str, Any]]) -> list[str]:
    out = []
    for s in summaries:
        if s["error"]:
            out.append(f"{label(s)}: not run: {s['error']}")
        for d in s["diverged"]:
            out.append(
                f"{label(s)}: seed {d['seed']} stopped at t = {d['stop_time']:.4g} s: "
                f"{d['stop_cause']}"
            )
    return out


def table(summaries: list[dict[str, Any]], caption: str, seeds: int, title: str = "") -> str:
    """The default plain-text table (``title`` on the first line); at most 80 columns for up to
    16-character names."""
    name_w = max([len("observer")] + [len(label(s)) + 1 for s in summaries])
    widths = [max(len(h), len(u), 8) for _, h, u, _ in TABLE_COLS]
    # wall time is short
    widths[-1] = max(len(TABLE_COLS[-1][1]), 5)

    def line(first: str, cells: list[str]) -> str:
        return (
            first.ljust(name_w)
            + "".join("  " + c.rjust(w) for c, w in zip(cells, widths, strict=True))
        ).rstrip()

    out = [title] if title else []
    out += [
        line("observer", [h for _, h, _, _ in TABLE_COLS]),
        line("", [u for _, _, u, _ in TABLE_COLS]),
    ]
    out.append("-" * len(out[-1 if not title else 1]))
    for s in summaries:
        mark = "" if _status(s) == "ok" else "*"
        out.append(line(label(s) + mark, [_num(s[k], f) for k, _, _, f in TABLE_COLS]))
        if seeds > 1:
            out.append(
                line(
                    "  +- std",
                    [
                        _num(s[k + "_std"], f) if k != "wall_time" else ""
                        for k, _, _, f in TABLE_COLS
                    ],
                )
            )
    out.append("")
    if seeds > 1:
        out.append(f"mean and standard deviation over {seeds} seeds")
    out += _wrap(ORDER_NOTE + "; * stopped or not run (below). " + caption)
    out += _notes(summaries)  # messages kept whole (not wrapped) for grep
    grid = two_way(summaries)
    if grid:
        out += ["", grid]
    return "\n".join(out)


def _wrap(text: str, width: int = 80) -> list[str]:
    import textwrap

    return textwrap.wrap(text, width) or [""]


def markdown(summaries: list[dict[str, Any]], caption: str, seeds: int) -> str:
    """A Markdown table of every metric (mean, and +- std with several seeds)."""
    head = ["observer", *(f"{h} [{u}]" for h, u, _ in ALL_COLS.values()), "status"]
    head = [h.replace("|", "\\|") for h in head]  # a literal | inside a Markdown cell
    out = ["| " + " | ".join(head) + " |", "|---|" + "---:|" * (len(head) - 2) + "---|"]
    for s in summaries:
        cells = []
        for k, (_, _, f) in ALL_COLS.items():
            c = _num(s[k], f)
            if seeds > 1 and k != "wall_time" and c != "-":
                c += f" ± {_num(s[k + '_std'], f)}"
            cells.append(c)
        out.append("| " + " | ".join([label(s), *cells, _status(s)]) + " |")
    out.append("")
    out.append(f"{ORDER_NOTE}. {caption}")
    out += [f"- {n}" for n in _notes(summaries)]
    grid = two_way(summaries)
    if grid:
        out += ["", "```", grid, "```"]
    return "\n".join(out)


def to_csv(summaries: list[dict[str, Any]]) -> str:
    """CSV, one row per observer: every metric and its std (full precision), the status."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    cols = [k for k in KEYS if k in ALL_COLS]
    ctl = any("controller" in s for s in summaries)  # a column only across controllers
    first = ["controller", "observer"] if ctl else ["observer"]
    w.writerow([*first, "seeds", *(c for k in cols for c in (k, k + "_std")), "status"])
    for s in summaries:
        vals = [repr(float(x)) for k in cols for x in (s[k], s[k + "_std"])]
        names = [s.get("controller"), s["observer"]] if ctl else [s["observer"]]
        w.writerow([*names, s["seeds"], *vals, _status(s)])
    return buf.getvalue()
