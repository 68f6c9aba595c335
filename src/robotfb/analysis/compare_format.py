"""Output formats of ``robotfb compare``: an 80-column table, Markdown, CSV and JSON.

Rows are in a stated order: the paper's ``model-free`` observer (the baseline) first, then the
others in the order asked for (``--all``: alphabetical). Each column has one number format.
The table shows the six headline metrics (RMS |e| over the transient and over the tail window,
named under the table); Markdown, CSV and JSON carry every metric of
:data:`robotfb.analysis.compare.KEYS` with its standard deviation over the seeds. On a pose task
the task error is shown as position (m) and orientation (rad) apart (``POSE_KEYS``), never as one
norm labelled m.
"""

from __future__ import annotations

import csv
import io
import math
from typing import Any

from robotfb.analysis.compare import KEYS, POSE_KEYS

#: key, header, unit, number format: the columns of the default table
TABLE_COLS: tuple[tuple[str, str, str, str], ...] = (
    ("rms_abs_e_transient", "RMS |e|", "0-10 s, m", ".2e"),
    ("rms_abs_e_tail", "RMS |e|", "tail, m", ".2e"),
    ("rms_velocity_error", "RMS |ve|", "rad/s", ".2e"),
    ("max_abs_tau", "max |tau|", "N m", ".1f"),
    ("tau_tv_per_s", "TV(tau)/s", "N m/s", ".1f"),
    ("wall_time", "wall", "s", ".3f"),
)
#: every metric: key -> (header, unit, format)
ALL_COLS: dict[str, tuple[str, str, str]] = {
    "rms_abs_e_tail": ("RMS |e| tail", "m", ".3e"),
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
#: a pose task's task-error columns, position (m) and orientation (rad) apart, in place of the
#: |e| columns whose norm would mix m and rad
POSE_TABLE_COLS: tuple[tuple[str, str, str, str], ...] = (
    ("final_abs_e_position", "final |e|p", "m", ".2e"),
    ("final_abs_e_orientation", "final |e|R", "rad", ".2e"),
)
POSE_COLS: dict[str, tuple[str, str, str]] = {
    "final_abs_e_position": ("final |e| position", "m", ".3e"),
    "final_abs_e_orientation": ("final |e| orientation", "rad", ".3e"),
    "rms_abs_e_tail_position": ("RMS |e| position, tail", "m", ".3e"),
    "rms_abs_e_tail_orientation": ("RMS |e| orientation, tail", "rad", ".3e"),
}
FORMATS = ("table", "markdown", "csv", "json")


def _pose(summaries: list[dict[str, Any]]) -> bool:
    return any("final_abs_e_position" in s for s in summaries)


def table_cols(summaries: list[dict[str, Any]]) -> tuple[tuple[str, str, str, str], ...]:
    """The table's columns: TABLE_COLS, with a pose task's |e| columns split by unit."""
    if not _pose(summaries):
        return TABLE_COLS
    return POSE_TABLE_COLS + tuple(c for c in TABLE_COLS if "abs_e" not in c[0])


def all_cols(summaries: list[dict[str, Any]]) -> dict[str, tuple[str, str, str]]:
    """Every metric's column: ALL_COLS, with a pose task's |e| columns split by unit."""
    if not _pose(summaries):
        return ALL_COLS
    return {**POSE_COLS, **{k: v for k, v in ALL_COLS.items() if "abs_e" not in k}}


ORDER_NOTE = "rows: model-free (the paper's observer, the baseline) first, then as asked"


def _num(v: float, spec: str) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if isinstance(v, float) and math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return format(v, spec)


def _status(summary: dict[str, Any]) -> str:
    if summary["error"]:
        return "not run"
    div = summary["diverged"]
    return "ok" if not div else f"stopped ({len(div)}/{summary['seeds']})"


def tail_note(summaries: list[dict[str, Any]]) -> str:
    """Which window the tail RMS covers: ``tail: the last 2.5 s of each run (...)``."""
    w = sorted(
        {s["tail_window"] for s in summaries if s.get("tail_window") == s.get("tail_window")}
    )
    span = " or ".join(f"{x:.4g}" for x in w) or "?"
    return f"tail: the last {span} s of each run (half the run, at most 10 s)."


def _notes(summaries: list[dict[str, Any]]) -> list[str]:
    out = []
    for s in summaries:
        if s["error"]:
            out.append(f"{s['observer']}: not run: {s['error']}")
        for d in s["diverged"]:
            out.append(
                f"{s['observer']}: seed {d['seed']} stopped at t = {d['stop_time']:.4g} s: "
                f"{d['stop_cause']}"
            )
    return out


def table(summaries: list[dict[str, Any]], caption: str, seeds: int, title: str = "") -> str:
    """The default plain-text table (``title`` on the first line); at most 80 columns for up to
    16-character names."""
    cols = table_cols(summaries)
    name_w = max([len("observer")] + [len(s["observer"]) + 1 for s in summaries])
    widths = [max(len(h), len(u), 8) for _, h, u, _ in cols]
    # wall time is short
    widths[-1] = max(len(cols[-1][1]), 5)

    def line(first: str, cells: list[str]) -> str:
        return (
            first.ljust(name_w)
            + "".join("  " + c.rjust(w) for c, w in zip(cells, widths, strict=True))
        ).rstrip()

    out = [title] if title else []
    out += [
        line("observer", [h for _, h, _, _ in cols]),
        line("", [u for _, _, u, _ in cols]),
    ]
    out.append("-" * len(out[-1 if not title else 1]))
    for s in summaries:
        mark = "" if _status(s) == "ok" else "*"
        out.append(line(s["observer"] + mark, [_num(s[k], f) for k, _, _, f in cols]))
        if seeds > 1:
            out.append(
                line(
                    "  +- std",
                    [_num(s[k + "_std"], f) if k != "wall_time" else "" for k, _, _, f in cols],
                )
            )
    out.append("")
    if seeds > 1:
        out.append(f"mean and standard deviation over {seeds} seeds")
    out += _wrap(ORDER_NOTE + "; * stopped or not run (below). " + tail_note(summaries) + " "
                 + caption)  # fmt: skip
    out += _notes(summaries)  # messages kept whole (not wrapped) for grep
    return "\n".join(out)


def _wrap(text: str, width: int = 80) -> list[str]:
    import textwrap

    return textwrap.wrap(text, width) or [""]


def markdown(summaries: list[dict[str, Any]], caption: str, seeds: int) -> str:
    """A Markdown table of every metric (mean, and +- std with several seeds)."""
    every = all_cols(summaries)
    head = ["observer", *(f"{h} [{u}]" for h, u, _ in every.values()), "status"]
    head = [h.replace("|", "\\|") for h in head]  # a literal | inside a Markdown cell
    out = ["| " + " | ".join(head) + " |", "|---|" + "---:|" * (len(head) - 2) + "---|"]
    for s in summaries:
        cells = []
        for k, (_, _, f) in every.items():
            c = _num(s[k], f)
            if seeds > 1 and k != "wall_time" and c != "-":
                c += f" ± {_num(s[k + '_std'], f)}"
            cells.append(c)
        out.append("| " + " | ".join([s["observer"], *cells, _status(s)]) + " |")
    out.append("")
    out.append(f"{ORDER_NOTE}. {tail_note(summaries)} {caption}")
    out += [f"- {n}" for n in _notes(summaries)]
    return "\n".join(out)


def to_csv(summaries: list[dict[str, Any]]) -> str:
    """CSV, one row per observer: every metric and its std (full precision), the tail window
    (s), the status."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    every = all_cols(summaries)
    cols = [k for k in (*KEYS, *POSE_KEYS) if k in every]
    head = ["observer", "seeds", *(c for k in cols for c in (k, k + "_std"))]
    w.writerow([*head, "tail_window", "status"])  # the window of rms_abs_e_tail, s
    for s in summaries:
        vals = [repr(float(x)) for k in cols for x in (s[k], s[k + "_std"])]
        w.writerow([s["observer"], s["seeds"], *vals, repr(float(s["tail_window"])), _status(s)])
    return buf.getvalue()
