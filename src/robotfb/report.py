"""Rendering of settings and metrics: rich tables for people, plain dicts for ``--json``."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

METRIC_ROWS = [
    ("max_abs_e", "max |e|", "m"),
    ("final_abs_e", "|e| at the end", "m"),
    ("rms_abs_e_tail", "RMS |e|, last 10 s", "m"),
    ("max_abs_qt", "max |qt|", "rad"),
    ("final_abs_qt", "|qt| at the end", "rad"),
    ("rms_velocity_error", "RMS |qh' - q'|", "rad/s"),
    ("max_abs_tau", "max |tau_i|", "N m"),
    ("rms_tau", "RMS |tau|", "N m"),
    ("simulated_time", "simulated time", "s"),
    ("wall_time", "wall time", "s"),
    ("real_time_factor", "real-time factor", "x"),
]


#: a pose task's |e| rows: position (m) and orientation (rad) apart, never one number in m
POSE_ROWS = [
    ("max_abs_e_position", "max |e| position", "m"),
    ("max_abs_e_orientation", "max |e| orientation", "rad"),
    ("final_abs_e_position", "|e| position at the end", "m"),
    ("final_abs_e_orientation", "|e| orientation at the end", "rad"),
    ("rms_abs_e_tail_position", "RMS |e| position, last 10 s", "m"),
    ("rms_abs_e_tail_orientation", "RMS |e| orientation, last 10 s", "rad"),
]


def _rows(metrics: dict[str, Any]) -> list[tuple[str, str, str]]:
    """METRIC_ROWS; for a pose task (split metrics present) POSE_ROWS instead of the |e| rows."""
    if "max_abs_e_position" not in metrics:
        return METRIC_ROWS
    return POSE_ROWS + [r for r in METRIC_ROWS if not r[0].endswith("_abs_e")
                        and r[0] != "rms_abs_e_tail"]  # fmt: skip


def fmt(v: Any) -> str:
    """Compact human formatting of numbers, vectors and nested values."""
    if isinstance(v, float) and math.isfinite(v):
        return f"{v:.4g}"
    if isinstance(v, list | tuple | np.ndarray):
        items = list(v)
        if (
            items
            and all(isinstance(x, float | int) for x in items)
            and len(set(items)) == 1
            and len(items) > 1
        ):
            return f"{fmt(items[0])} (each of {len(items)})"
        return "[" + ", ".join(fmt(x) for x in items) + "]"
    return str(v)


def flatten(d: dict[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    """Nested dict as ``(dotted.key, value)`` rows."""
    rows: list[tuple[str, Any]] = []
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            rows += flatten(v, key + ": ")
        else:
            rows.append((key, v))
    return rows


def settings_table(settings: dict[str, Any], title: str = "Settings") -> Any:
    """A two-column rich table of every setting."""
    from rich.table import Table
    from rich.text import Text

    table = Table(title=title, show_header=True, header_style="bold")
    table.add_column("setting")
    table.add_column("value", overflow="fold")
    for k, v in flatten(settings):
        table.add_row(Text(k), Text(fmt(v)))
    return table


def metrics_table(metrics: dict[str, Any], title: str = "Metrics") -> Any:
    """A rich table of a run's metrics with units."""
    from rich.table import Table
    from rich.text import Text

    table = Table(title=title, show_header=True, header_style="bold")
    table.add_column("metric")
    table.add_column("value", justify="right")
    table.add_column("unit")
    for key, label, unit in _rows(metrics):
        if key in metrics:
            if key == "rms_abs_e_tail" and "tail_window" in metrics:  # the window it used
                label = f"RMS |e|, last {metrics['tail_window']:.4g} s"
            table.add_row(Text(label), Text(fmt(metrics[key])), Text(unit))
    status = (
        "completed"
        if metrics.get("completed")
        else (f"STOPPED at t = {fmt(metrics.get('stop_time'))} s: {metrics.get('stop_cause')}")
    )
    table.add_row("status", Text(status), "")
    return table


def _jsonable(v: Any) -> Any:
    if isinstance(v, dict):
        return {k: _jsonable(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_jsonable(x) for x in v]
    if isinstance(v, np.ndarray):
        return _jsonable(v.tolist())
    if isinstance(v, np.floating | np.integer):
        return v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return None if math.isnan(v) else ("inf" if v > 0 else "-inf")
    return v


def to_json(obj: dict[str, Any]) -> str:
    """JSON text (NaN becomes null, numpy values become plain numbers)."""
    return json.dumps(_jsonable(obj), indent=2)
