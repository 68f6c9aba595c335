"""Figures of a run and of a comparison of observers, laid out to be read in print.

A run (:func:`figure_run`): Fig. 1 e(t); |e(t)| on a log axis; Fig. 2 xd vs x; q' and its
estimate qh'; the estimation error |qh'_i - q'_i| on a log axis (the estimate lies on q' at any
readable scale); Fig. 3 qt(t); Fig. 4 tau(t); for pose tasks the orientation error (rad) apart
from the position error (m). When the transient dwarfs the rest (the paper's qh'(0) = 20 rad/s
makes a 169 N m torque spike) a signal is drawn on two axes side by side: the first
:data:`TRANSIENT_MAX` s at full scale (narrow) and the rest scaled to itself (wide), so neither
is a solid block. Legends sit to the right of their axes, off the data
(:func:`robotfb.view.overlap.overlaps` checks it). Log axes take their limits from the data
after the transient (an exact e(0) = 0 start would stretch them to 1e-11). Series longer than
:data:`MAX_POINTS` are thinned to a min/max envelope per bin (every peak kept), so an SVG stays
small. The format follows the file name: ``.png`` (``dpi``), ``.svg`` or ``.pdf``.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from robotfb.view.overlap import legend_outside

if TYPE_CHECKING:  # pragma: no cover
    from robotfb.sim.result import SimResult

FORMATS = (".png", ".svg", ".pdf")
#: a transient whose peak exceeds this multiple of the later peak gets its own axes
INSET_RATIO = 4.0
#: the transient window: this fraction of the run, at most TRANSIENT_MAX s
TRANSIENT_FRACTION = 0.05
TRANSIENT_MAX = 2.0
#: series longer than this are drawn as a min/max envelope of MAX_POINTS / 2 bins
MAX_POINTS = 4000
#: a log axis spans at most this many decades below its top
LOG_DECADES = 9
#: a log axis spanning more decades than this has minor ticks at 2 and 5 only (not 2..9): the
#: grid stays readable, and the figure is drawn faster (each tick is several artists)
MINOR_DECADES = 3


def task_labels(res: SimResult) -> list[str]:
    """Names of the task coordinates: from the robot's ``task`` setting (``"pose (x, y, z, rx,
    ry, rz)"``), else ``x1, x2, ...`` (the paper's planar coordinates)."""
    m = res.e.shape[1]
    task = str((res.settings.get("robot parameters") or {}).get("task", ""))
    found = re.search(r"\(([^)]*)\)", task)
    if found:
        labels = [s.strip() for s in found.group(1).split(",")]
        if len(labels) == m:
            return labels
    return [f"x{i + 1}" for i in range(m)]


def title(res: SimResult) -> str:
    """``robot, observer, dt`` of a run (and its stop, if it stopped)."""
    s = res.settings
    parts = [
        f"robot {s.get('robot', '?')}",
        f"observer {s.get('observer', '?')}",
        f"dt = {res.dt:g} s" if res.dt is not None else "dt = ?",
        f"trajectory {s.get('trajectory', '?')}",
    ]
    head = ", ".join(parts)
    if not res.completed:
        head += f"\nstopped at t = {res.stop_time:.4g} s: {res.stop_cause}"
    return head


def _transient_end(t: np.ndarray) -> float:
    if t.size < 2:
        return 0.0
    return min(TRANSIENT_MAX, TRANSIENT_FRACTION * float(t[-1]))


def thin(t: np.ndarray, y: np.ndarray, n: int = MAX_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """At most about ``n`` samples of ``(t, y)`` (y 1-D): per bin the samples at its minimum and
    maximum, in time order, so every peak and dip stays drawn."""
    if t.size <= n:
        return t, y
    k = -(-t.size // (n // 2))  # samples per bin
    m = t.size // k * k
    seg = np.where(np.isfinite(y[:m]), y[:m], 0.0).reshape(-1, k)
    base = np.arange(0, m, k)
    i, j = base + seg.argmin(axis=1), base + seg.argmax(axis=1)
    idx = np.concatenate([np.minimum(i, j), np.maximum(i, j), np.arange(m, t.size)])
    idx = np.unique(idx)
    return t[idx], y[idx]


def _lines(ax: Any, t: np.ndarray, y: np.ndarray, labels: list[str], **kw: Any) -> None:
    for i, lab in enumerate(labels):
        tt, yy = thin(t, y[:, i])
        ax.plot(tt, yy, lw=kw.get("lw", 1.0), ls=kw.get("ls", "-"), color=f"C{i % 10}", label=lab)


def _dwarfed(t: np.ndarray, y: np.ndarray) -> bool:
    """Whether the transient's peak is far above the rest (the transient gets its own axes)."""
    late = t > _transient_end(t)
    if t.size < 10 or late.sum() < 2 or not np.isfinite(y).all():
        return False
    peak_all, peak_late = float(np.max(np.abs(y))), float(np.max(np.abs(y[late])))
    return peak_late > 0 and peak_all > INSET_RATIO * peak_late


def _signal(fig: Any, cell: Any, t: np.ndarray, y: np.ndarray, labels: list[str], head: str,
            ylabel: str, extra: Any = None) -> list[Any]:  # fmt: skip
    """A signal in a grid cell: one axes, or the transient (narrow, full scale) beside the rest
    (wide, its own scale) when the transient dwarfs the rest. ``extra(ax, t, mask)`` draws more
    lines on each axes. Returns the axes."""
    if not _dwarfed(t, y):
        ax = fig.add_subplot(cell)
        _lines(ax, t, y, labels)
        if extra is not None:
            extra(ax, np.ones(t.size, bool))
        ax.set(title=head, xlabel="time [s]", ylabel=ylabel)
        legend_outside(ax)
        return [ax]
    t_end = _transient_end(t)
    sub = cell.subgridspec(1, 2, width_ratios=(1, 3), wspace=0.05)
    a0, a1 = fig.add_subplot(sub[0]), fig.add_subplot(sub[1])
    early, late = t <= t_end, t >= t_end
    _lines(a0, t[early], y[early], labels)
    _lines(a1, t[late], y[late], labels)
    if extra is not None:
        extra(a0, early)
        extra(a1, late)
    a0.set(title=f"0-{t_end:g} s, full scale", xlabel="time [s]", ylabel=ylabel)
    a0.title.set_fontsize(8)
    a1.set(title=f"{head}, t > {t_end:g} s", xlabel="time [s]")
    a1.set_xlim(t_end, float(t[-1]))
    legend_outside(a1)
    return [a0, a1]


def _log_limits(ax: Any, t: np.ndarray, ys: list[np.ndarray]) -> None:
    """y limits of a log axis from the samples after the transient (module docstring)."""
    late = t > _transient_end(t)
    vals = np.concatenate([y[late] if late.sum() >= 2 else y for y in ys])
    vals = vals[np.isfinite(vals) & (vals > 0)]
    if not vals.size:
        return
    top = float(max(np.nanmax(y[np.isfinite(y)]) if np.isfinite(y).any() else 0 for y in ys))
    # the 0.5th percentile: a few zero crossings of a signed error do not set the axis
    lo = max(float(np.percentile(vals, 0.5)), top * 10.0**-LOG_DECADES)
    ax.set_ylim(lo / 2, top * 2)
    sparse_minor(ax)


def sparse_minor(ax: Any) -> None:
    """Minor ticks at 2 and 5 of each decade on a log y axis spanning more than
    :data:`MINOR_DECADES` decades (matplotlib's default, 2..9, otherwise)."""
    from matplotlib.ticker import LogLocator

    lo, hi = ax.get_ylim()
    if ax.get_yscale() == "log" and lo > 0 and math.log10(hi / lo) > MINOR_DECADES:
        ax.yaxis.set_minor_locator(LogLocator(subs=(2.0, 5.0)))


def _semilog(ax: Any, t: np.ndarray, ys: list[np.ndarray], labels: list[str], **kw: Any) -> None:
    for i, (y, lab) in enumerate(zip(ys, labels, strict=True)):
        pos = np.where(y > 0, y, np.nan)
        tt, yy = thin(t, pos)
        ax.semilogy(tt, yy, lw=kw.get("lw", 1.0), color=f"C{i % 10}", label=lab)
    _log_limits(ax, t, ys)


def figure_run(res: SimResult) -> Any:
    """The run's figure (module docstring) as a matplotlib Figure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = res.t
    n = res.q.shape[1]
    labels = task_labels(res)
    pose = any(lab.startswith("r") for lab in labels)
    ip = [i for i, lab in enumerate(labels) if not lab.startswith("r")]
    ir = [i for i, lab in enumerate(labels) if lab.startswith("r")]
    joints = [str(i + 1) for i in range(n)]
    rows = 4
    fig = plt.figure(figsize=(13, 3.0 * rows + 0.6), layout="constrained")
    gs = fig.add_gridspec(rows, 2)
    # Fig. 1 (position part) and |e| on a log axis
    e_head = "Fig. 1  task error e(t)" + (", position" if pose else "")
    _signal(fig, gs[0, 0], t, res.e[:, ip], [f"e_{labels[i]}" for i in ip], e_head, "e [m]")
    ax = fig.add_subplot(gs[0, 1])
    if pose:
        ys = [np.linalg.norm(res.e[:, ip], axis=1), np.linalg.norm(res.e[:, ir], axis=1)]
        _semilog(ax, t, ys, ["|e| position [m]", "|e| orientation [rad]"])
        ax.set(ylabel="|e| [m], orientation [rad]")
    else:
        _semilog(ax, t, [np.linalg.norm(res.e, axis=1)], ["|e| [m]"])
        ax.set(ylabel="|e| [m]")
    ax.set(title="|e(t)|, log axis", xlabel="time [s]")
    legend_outside(ax)
    # Fig. 2: the path, with start markers
    ax = fig.add_subplot(gs[1, 0])
    a, b = _path_axes(labels, res.xd)
    if res.x.shape[1] > max(a, b) and t.size:
        ax.plot(res.x[:, a], res.x[:, b], color="C0", lw=1.6, label="end-effector x")
        ax.plot(res.xd[:, a], res.xd[:, b], "--", color="C1", lw=1.0, label="desired xd")
        ax.plot(res.x[0, a], res.x[0, b], "o", color="C0", ms=6, label="x(0)")
        ax.plot(res.xd[0, a], res.xd[0, b], "s", mfc="none", color="C1", label="xd(0)")
    ax.set(title="Fig. 2  xd vs x", xlabel=f"{labels[a]} [m]", ylabel=f"{labels[b]} [m]")
    ax.set_aspect("equal", adjustable="datalim")
    legend_outside(ax)
    # Fig. 3
    _signal(fig, gs[1, 1], t, res.q - res.qh, [f"qt{j}" for j in joints],
            "Fig. 3  observation error qt(t)", "qt [rad]")  # fmt: skip

    # velocity: q' (solid) with qh' (thin dashed), and the estimation error on a log axis
    def estimate(ax_: Any, mask: np.ndarray) -> None:
        for i in range(n):
            tt, yy = thin(t[mask], res.dqh[mask, i])
            ax_.plot(tt, yy, "--", lw=0.7, color=f"C{i % 10}", label=f"qh'{joints[i]}")

    _signal(fig, gs[2, 0], t, res.dq, [f"q'{j}" for j in joints],
            "velocity q' (solid), estimate qh' (dashed)", "[rad/s]", extra=estimate)  # fmt: skip
    ax = fig.add_subplot(gs[2, 1])
    _semilog(ax, t, [np.abs(res.dqh[:, i] - res.dq[:, i]) for i in range(n)],
             [f"|qh'{j} - q'{j}|" for j in joints], lw=0.8)  # fmt: skip
    ax.set(title="velocity estimation error, log axis", xlabel="time [s]", ylabel="[rad/s]")
    legend_outside(ax)
    # Fig. 4, and the orientation error of a pose task
    cell = gs[3, 0] if pose else gs[3, :]
    _signal(fig, cell, t, res.tau, [f"tau{j}" for j in joints], "Fig. 4  control torque tau(t)",
            "tau [N m]")  # fmt: skip
    if pose:
        _signal(fig, gs[3, 1], t, res.e[:, ir], [f"e_{labels[i]}" for i in ir],
                "task error e(t), orientation", "e [rad]")  # fmt: skip
    for a_ in fig.axes:
        a_.grid(True, which="both", alpha=0.3)
    fig.suptitle(title(res), color="black" if res.completed else "red")
    return fig


def _path_axes(labels: list[str], xd: np.ndarray) -> tuple[int, int]:
    """The two position coordinates of the path plot: those the desired path moves most along."""
    pos = [i for i, lab in enumerate(labels) if not lab.startswith("r")] or list(range(len(labels)))
    if len(pos) <= 2:
        return (pos[0], pos[-1]) if len(pos) == 2 else (0, min(1, xd.shape[1] - 1))
    span = np.ptp(xd[:, pos], axis=0) if xd.size else np.zeros(len(pos))
    a, b = sorted(np.argsort(span)[-2:])
    return pos[a], pos[b]


def save(fig: Any, path: str | Path, dpi: int = 110) -> Path:
    """Write ``fig`` to ``path`` (.png, .svg or .pdf) and close it."""
    import matplotlib.pyplot as plt

    from robotfb.errors import DPI_MAX

    p = Path(path)
    if p.suffix.lower() not in FORMATS:
        plt.close(fig)
        raise ValueError(f"{p}: a figure is a .png, .svg or .pdf file")
    if isinstance(dpi, bool) or not isinstance(dpi, int | float) or not 10 <= dpi <= DPI_MAX:
        plt.close(fig)
        raise ValueError(f"dpi must be in 10..{DPI_MAX} (got {dpi!r:.40})")
    p.parent.mkdir(parents=True, exist_ok=True)
    if p.suffix.lower() == ".png":
        layout_once(fig, dpi)
    fig.savefig(p, dpi=dpi)
    plt.close(fig)
    return p


def layout_once(fig: Any, dpi: float) -> None:
    """Run the figure's layout engine once, at the resolution it is saved at (``dpi``, dots
    per inch), and detach it: ``savefig`` with a layout engine draws the whole figure twice
    (once without output, for the layout), without one once. The pixels of the PNG are the
    same (tests/test_plots.py), drawn in less time, which a Ctrl-C waits for
    (``benchmarks/bench_figures.py``)."""
    engine = fig.get_layout_engine()
    if engine is None:
        return
    fig.set_dpi(dpi)
    engine.execute(fig)
    try:
        fig.set_layout_engine(None)
    except (RuntimeError, ValueError):  # an engine that cannot be detached: drawn as before
        pass


def plot_run(res: SimResult, path: str | Path, dpi: int = 110) -> Path:
    """Draw the run's figures (module docstring) into ``path`` (.png, .svg or .pdf)."""
    if Path(path).suffix.lower() not in FORMATS:
        raise ValueError(f"{path}: a figure is a .png, .svg or .pdf file")
    return save(figure_run(res), path, dpi)


#: the moving-RMS window of the comparison curves: this fraction of the run
SMOOTH_FRACTION = 0.01


def moving_rms(t: np.ndarray, y: np.ndarray, frac: float = SMOOTH_FRACTION) -> tuple[Any, Any]:
    """RMS of ``y`` over windows of ``frac`` of the run (at least one sample), sampled every
    half window: noisy per-sample errors become readable curves; a noise-free decay keeps its
    shape. Returns ``(t_mid, rms)``."""
    k = max(1, round(frac * t.size))
    if k == 1 or t.size < 2 * k:
        return t, y
    c = np.concatenate([[0.0], np.cumsum(np.where(np.isfinite(y), y, 0.0) ** 2)])
    starts = np.arange(0, t.size - k + 1, max(1, k // 2))
    return t[starts + k // 2], np.sqrt(np.maximum(c[starts + k] - c[starts], 0.0) / k)


def figure_compare(rows: list[Any], head: str | None = None) -> Any:
    """|e(t)| and |qh' - q'| of every observer on log axes (a Figure).

    Each curve is the moving RMS (:func:`moving_rms`) of the run's error; with several seeds
    the mean over the seeds with a band from the smallest to the largest seed. An observer
    whose error is exactly 0 on an axis (``exact``'s velocity error) is not drawn there and that
    axis' legend says so. ``head`` is the figure title (default: robot, trajectory, dt, noise).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 1, figsize=(11, 7.5), sharex=True, layout="constrained")
    seeds = max((len(r.band) for r in rows), default=1)
    for k, row in enumerate(rows):
        if not len(row.band):
            continue
        color = f"C{k % 10}"
        r = row.result
        label = (
            row.name
            if getattr(row, "controller", None) is None
            else f"{row.controller} / {row.name}"
        )
        if r is not None and not r.completed:
            label += f" (stopped at {r.stop_time:.3g} s)"
        for i, a in enumerate(ax):
            t, mean, lo, hi = row.band.curve(i)  # robotfb.analysis.compare.Band
            if not (mean > 0).any():
                a.plot([], [], lw=0, label=f"{label}: exactly 0, not drawn on a log axis")
                continue
            tt, yy = thin(t, np.where(mean > 0, mean, np.nan))
            a.plot(tt, yy, lw=1.1, color=color, label=label)
            if len(row.band) > 1:
                a.fill_between(t, np.where(lo > 0, lo, np.nan), hi, color=color, alpha=0.2, lw=0)
    note = f"mean over {seeds} seeds, band: min to max" if seeds > 1 else "one run each"
    window = f"moving RMS over {SMOOTH_FRACTION:.0%} of the run"
    for a in ax:
        a.set_yscale("log")
        sparse_minor(a)
        a.grid(True, which="both", alpha=0.3)
        legend_outside(a, title=f"{note}\n{window}", title_fontsize=7)
    ax[0].set(ylabel="|e| [m]", title="task error")
    ax[1].set(ylabel="|qh' - q'| [rad/s]", xlabel="time [s]", title="velocity-estimation error")
    first = next((r.result for r in rows if r.result is not None), None)
    if head is None and first is not None:
        s = first.settings
        noise = (s.get("sensing") or {}).get("noise std [rad]", 0)
        head = (
            f"Observers on robot {s.get('robot', '?')}, trajectory {s.get('trajectory', '?')}, "
            f"dt = {first.dt:g} s, encoder noise {noise:g} rad"
        )
    if head:
        fig.suptitle(head)
    return fig


def figure_metric_bars(summaries: list[dict[str, Any]], runs: dict[str, list[dict[str, Any]]],
                       keys: list[str]) -> Any:  # fmt: skip
    """One panel per metric in ``keys`` (log axes): per observer a dot at the mean over the
    seeds and a bar from the smallest to the largest seed; an observer whose value is 0 or
    that was not run is named as such."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from robotfb.view.labels import label

    names = [s["observer"] for s in summaries]
    fig, axes = plt.subplots(1, len(keys), figsize=(3.3 * len(keys) + 1.5, 0.42 * len(names) + 1.6),
                             layout="constrained", sharey=True)  # fmt: skip
    axes = [axes] if len(keys) == 1 else list(axes)
    pos = np.arange(len(names))
    for ax, key in zip(axes, keys, strict=True):
        for i, (n, s) in enumerate(zip(names, summaries, strict=True)):
            mean = s.get(key)
            vals = [r.get(key) for r in runs.get(n, []) if isinstance(r.get(key), int | float)]
            vals = [v for v in vals if v > 0 and math.isfinite(v)]
            if not (isinstance(mean, int | float) and mean > 0 and math.isfinite(mean)):
                ax.text(0.02, i, "0 or not run", transform=ax.get_yaxis_transform(), va="center",
                        fontsize=7, color="0.4")  # fmt: skip
                continue
            if len(vals) > 1:
                ax.plot([min(vals), max(vals)], [i, i], "-", color=f"C{i % 10}", lw=2, alpha=0.5)
            ax.plot([mean], [i], "o", color=f"C{i % 10}", ms=6)
        ax.set_xscale("log")
        from robotfb.explore.plots import _log_ticks

        _log_ticks(ax, [v for v in ax.get_xlim()])
        ax.set_title(label(key), fontsize=9)
        ax.grid(True, axis="x", which="both", alpha=0.3)
        ax.set_ylim(len(names) - 0.5, -0.5)
    axes[0].set_yticks(pos, names)
    seeds = max((s.get("seeds") or 1) for s in summaries) if summaries else 1
    fig.suptitle(f"dot: mean over {seeds} seeds, bar: min to max" if seeds > 1 else "one run each",
                 fontsize=10)  # fmt: skip
    return fig
