"""``robotfb report``: one self-contained HTML page of a run, a sweep or a comparison.

- a run (``.npz`` or ``.csv`` of ``simulate --save``): the headline metrics, the settings that
  differ from the paper's scenario, the run's figure (SVG inline), its 3-D view
  (:mod:`robotfb.view.animation`, in an iframe) and the full configuration (TOML);
- a sweep (``.csv`` or ``.parquet`` of ``sweep --out``): the map or curve of the headline
  metrics over the varied keys and the table of every run;
- a comparison (``.json`` of ``compare --json``): the metrics of each observer as bars (mean,
  and the seeds' range) and as a table, the sensing and every observer's settings.

Names and units come from :mod:`robotfb.view.labels`. The page loads nothing from the network
(figures are inline SVG, the 3-D view carries its viewer).
"""

from __future__ import annotations

import html as _html
import io
import json
import math
from pathlib import Path
from typing import Any

from robotfb.errors import RobotfbError, cut
from robotfb.view.labels import label

#: the headline metrics of a sweep page, in this order when present
SWEEP_METRICS = ("rms_abs_e_tail", "rms_velocity_error", "max_abs_tau")
#: rows of the sweep table shown at most (the page says how many of how many)
MAX_ROWS = 400
CSS = """
body { font: 14px/1.45 system-ui, sans-serif; max-width: 1320px; margin: 1.5em auto;
  padding: 0 1em; color: #222; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; margin-top: 1.6em; border-bottom: 1px solid #ddd; }
table { border-collapse: collapse; font-size: 13px; }
td, th { border: 1px solid #ddd; padding: 2px 8px; text-align: left; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
pre { background: #f6f6f6; padding: 8px; overflow: auto; max-height: 420px; font-size: 12px; }
.fig svg { max-width: 100%; height: auto; }
iframe.robotfb-view { width: 100%; height: 640px; border: 1px solid #ccc; }
.note { color: #555; }
"""


def esc(text: Any) -> str:
    """HTML-escaped text."""
    return _html.escape(str(text), quote=True)


def num(v: Any) -> str:
    """A number as the tables show it (4 significant digits); other values as text."""
    if isinstance(v, bool) or v is None:
        return "" if v is None else str(v)
    if isinstance(v, float):
        return f"{v:.4g}" if math.isfinite(v) else str(v)
    if isinstance(v, list | tuple):
        return "[" + ", ".join(num(x) for x in v) + "]"
    return str(v)


def table(head: list[str], rows: list[list[Any]]) -> str:
    """An HTML table (numbers right-aligned)."""
    out = ["<table><tr>" + "".join(f"<th>{esc(h)}</th>" for h in head) + "</tr>"]
    for r in rows:
        cells = []
        for v in r:
            cls = ' class="num"' if isinstance(v, int | float) and not isinstance(v, bool) else ""
            cells.append(f"<td{cls}>{esc(num(v))}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    return "\n".join(out) + "</table>"


def svg(fig: Any) -> str:
    """A matplotlib figure as inline SVG (the figure is closed)."""
    import matplotlib.pyplot as plt

    buf = io.StringIO()
    fig.savefig(buf, format="svg")
    plt.close(fig)
    text = buf.getvalue()
    return '<div class="fig">' + text[text.index("<svg") :] + "</div>"


def page(title: str, sections: list[tuple[str, str]], intro: str = "") -> str:
    """The whole page: a title, an introduction and ``(heading, html)`` sections."""
    body = "".join(f"<h2>{esc(h)}</h2>\n{content}\n" for h, content in sections)
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>{esc(title)}</title><style>{CSS}</style></head><body>"
        f"<h1>{esc(title)}</h1>{intro}\n{body}</body></html>\n"
    )


# a run ------------------------------------------------------------------------------------------


def run_page(res: Any, name: str, view: bool = True) -> str:
    """The page of one run (module docstring); ``view=False`` leaves out the 3-D view."""
    from robotfb.config_toml import differences, dumps
    from robotfb.plots import figure_run, title
    from robotfb.view.labels import METRICS, MIXED_ON_POSE, is_pose

    metrics = res.metrics()
    pose = is_pose(res.settings)
    rows = [
        [label(k, pose=pose), metrics[k]]
        for k in METRICS
        if k in metrics
        and metrics[k] is not None
        and not (pose and k in MIXED_ON_POSE)
        and k != "samples"
    ]
    status = (
        "completed" if res.completed else f"stopped at t = {res.stop_time:.4g} s: {res.stop_cause}"
    )
    sections = [
        ("Headline metrics", table(["metric", "value"], rows) + f"<p>status: {esc(status)}</p>")
    ]
    diff_html = "<p class='note'>the configuration was not saved with the run</p>"
    if res.config:
        from robotfb.config import RunConfig

        try:
            diff = differences(RunConfig.model_validate(res.config))
            diff_html = (
                table(["key", "value"], [[_named(k), v] for k, v in diff])
                if diff
                else "<p>none: the paper's Section V scenario</p>"
            )
        except Exception as exc:  # a configuration of another version: show it, say why
            diff_html = f"<p class='note'>not compared with the defaults: {esc(exc)}</p>"
    sections.append(("Settings that differ from the paper's scenario", diff_html))
    sections.append(("Figures", svg(figure_run(res))))
    if view:
        sections.append(("3-D view", _view(res)))
    if res.config:
        sections.append(("Full configuration (resolved)", f"<pre>{esc(dumps(res.config))}</pre>"))
    sections.append(("Settings of the run", _settings(res.settings)))
    return page(f"robotfb run: {title(res)}", sections, f"<p class='note'>from {esc(name)}</p>")


def _named(key: str) -> str:
    """``"readable name [unit] (dotted.key)"``, or the key alone when it has no other name."""
    name = label(key)
    return key if name == key else f"{name} ({key})"


def _settings(settings: dict[str, Any]) -> str:
    from robotfb.report import flatten

    return table(["setting", "value"], [[k, v] for k, v in flatten(settings)])


def _view(res: Any) -> str:
    from robotfb.view.animation import html as view_html

    try:
        doc = view_html(res, embedded=True)
    except (ValueError, RobotfbError) as exc:
        return f"<p class='note'>no 3-D view: {esc(exc)}</p>"
    size = len(doc.encode())
    return (
        f'<iframe class="robotfb-view" title="3-D view" srcdoc="{esc(doc)}"></iframe>'
        f"<p class='note'>press play to watch it in real time; the slider sets the time "
        f"({size / 1e6:.1f} MB of the page)</p>"
    )


# a sweep ----------------------------------------------------------------------------------------


def varied_keys(rows: list[dict[str, Any]]) -> list[str]:
    """The configuration keys (dotted columns) that take more than one value, the seed last."""
    keys = [k for k in (rows[0] if rows else {}) if "." in k]
    varied = [k for k in keys if len({repr(r.get(k)) for r in rows}) > 1]
    return sorted(varied, key=lambda k: k == "sensing.seed")


def sweep_page(rows: list[dict[str, Any]], name: str) -> str:
    """The page of a sweep's rows (module docstring)."""
    from robotfb.explore.plots import figure_sweep

    if not rows:
        raise RobotfbError(f"{name}: the sweep has no rows")
    keys = varied_keys(rows)
    axes = [k for k in keys if k != "sensing.seed"][:2] or keys[:1]
    status = {
        s: sum(r.get("status") == s for r in rows) for s in ("completed", "stopped", "refused")
    }
    intro = (
        f"<p class='note'>from {esc(name)}: {len(rows)} runs "
        f"({', '.join(f'{v} {k}' for k, v in status.items())}); varied: "
        f"{esc(', '.join(label(k) for k in keys) or 'nothing')}</p>"
    )
    sections = []
    metrics = [m for m in SWEEP_METRICS if m in rows[0]]
    if axes:
        figs = "".join(svg(figure_sweep(rows, axes, m)) for m in metrics)
        sections.append(("Figures", figs or "<p>no metric to draw</p>"))
    cols = [*keys, "status", *metrics]
    shown = rows[:MAX_ROWS]
    note = "" if len(shown) == len(rows) else f"<p>{len(shown)} of {len(rows)} runs shown</p>"
    head = [label(c) for c in cols]
    sections.append(("Runs", note + table(head, [[r.get(c) for c in cols] for r in shown])))
    return page("robotfb sweep", sections, intro)


# a comparison -----------------------------------------------------------------------------------


def compare_page(doc: dict[str, Any], name: str) -> str:
    """The page of a ``compare --json`` document (module docstring)."""
    from robotfb.analysis import compare_format as cf
    from robotfb.plots import figure_metric_bars

    obs = doc.get("observers")
    if not isinstance(obs, list) or not obs:
        raise RobotfbError(f"{name}: not a compare --json document (no 'observers' list)")
    bad = next(
        (s for s in obs if not (isinstance(s, dict) and isinstance(s.get("observer"), str))), 0
    )
    if bad != 0:  # each row is an object naming its observer
        raise RobotfbError(
            f"{name}: not a compare --json document (an 'observers' entry is {cut(repr(bad), 60)}, "
            "not an object with an 'observer' name)"
        )
    cols = cf.all_cols(obs)
    head = ["observer", "seeds", *(f"{h} [{u}]" for h, u, _ in cols.values()), "status"]
    rows = []
    for s in obs:
        st = "not run: " + s["error"] if s.get("error") else (
            f"stopped ({len(s['diverged'])}/{s['seeds']})" if s.get("diverged") else "ok"
        )  # fmt: skip
        rows.append([s["observer"], s.get("seeds"), *(s.get(k) for k in cols), st])
    keys = [k for k, *_ in cf.table_cols(obs) if k != "wall_time"]
    sections = [
        ("Metrics", svg(figure_metric_bars(obs, doc.get("runs") or {}, keys))),
        ("Table (mean over the seeds)", table(head, rows)),
    ]
    sensing = doc.get("sensing") or {}
    sections.append(
        (
            "Sensing",
            table(["key", "value"], [[label(f"sensing.{k}"), v] for k, v in sensing.items()]),
        )
    )
    for obs_name, st in (doc.get("settings") or {}).items():
        from robotfb.report import flatten

        sections.append(
            (f"Observer {obs_name}", table(["setting", "value"], [[k, v] for k, v in flatten(st)]))
        )
    seeds = max((s.get("seeds") or 1) for s in obs)
    intro = (
        f"<p class='note'>from {esc(name)}: {len(obs)} observers, {seeds} seed(s) each; "
        f"{esc(cf.ORDER_NOTE)}</p>"
    )
    return page("robotfb comparison of observers", sections, intro)


# the command ------------------------------------------------------------------------------------


def kind(path: Path) -> str:
    """``run``, ``sweep`` or ``compare``, from the file's suffix and first line."""
    suffix = path.suffix.lower()
    if suffix == ".npz":
        return "run"
    if suffix == ".json":
        return "compare"
    if suffix == ".parquet":
        return "sweep"
    if suffix == ".csv":
        with open(path, encoding="utf-8", errors="replace") as f:
            first = f.readline()
        return "run" if first.startswith("t,") else "sweep"
    raise RobotfbError(
        f"{path}: a report is made of a run (.npz, .csv), a sweep (.csv, .parquet) or a "
        "comparison (.json)"
    )


def _sweep_rows(src: Path) -> list[dict[str, Any]]:
    """The rows of a sweep file, read as ``robotfb sweep`` reads its own (the columns from
    the file's header)."""
    import csv

    from robotfb.explore.store import Store

    try:
        if src.suffix.lower() == ".parquet":
            import pyarrow.parquet as pq

            names = pq.read_schema(src).names
        else:
            with open(src, encoding="utf-8", newline="") as f:
                names = next(csv.reader(f), [])
    except Exception as exc:  # unreadable: one line naming the file
        raise RobotfbError(f"{src}: cannot read it as a sweep ({exc})") from None
    missing = [c for c in ("run", "status") if c not in names]
    if missing:
        raise RobotfbError(f"{src}: not a sweep (no {' or '.join(missing)} column)")
    return Store(src, names).read()


def report(source: str | Path, out: str | Path, view: bool = True) -> tuple[Path, int, str]:
    """Write the report of ``source`` to ``out`` (.html); returns the path, its size in bytes
    and the kind of source."""
    src, dst = Path(source), Path(out)
    if not src.is_file():
        raise RobotfbError(f"{src}: no such file")
    what = kind(src)
    if what == "run":
        from robotfb.sim.result import SimResult

        try:
            res = SimResult.load(src)
        except (ValueError, KeyError, OSError) as exc:
            said = str(exc)
            why = said if "not a saved run" in said else f"{src}: not a saved run ({said})"
            raise RobotfbError(why) from None
        text = run_page(res, src.name, view=view)
    elif what == "sweep":
        text = sweep_page(_sweep_rows(src), src.name)
    else:
        try:
            doc = json.loads(src.read_text(encoding="utf-8"))
        except (ValueError, OSError) as exc:
            raise RobotfbError(f"{src}: not JSON ({exc})") from None
        if not isinstance(doc, dict):
            raise RobotfbError(f"{src}: not a compare --json document")
        text = compare_page(doc, src.name)
    dst.write_text(text, encoding="utf-8")
    return dst, dst.stat().st_size, what
