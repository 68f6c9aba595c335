"""Figures of sweeps, studies and regions of attraction (matplotlib; .png, .svg or .pdf).

Axis and colour-bar labels are the readable names with units of :mod:`robotfb.view.labels`
(``simulation.dt`` is "sample period dt [s]"); legends sit beside the axes, off the data and
off the heat map's cells (:func:`robotfb.view.overlap.overlaps`). Each ``figure_*`` function
returns the matplotlib Figure; each ``plot_*`` writes it to a file.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from robotfb.view.labels import label
from robotfb.view.overlap import legend_outside


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _numeric(vals: Sequence[Any]) -> bool:
    return all(isinstance(v, int | float) and not isinstance(v, bool) for v in vals)


def _axis(vals: Sequence[Any]) -> tuple[list[float], list[Any] | None]:
    """Positions of the values on an axis, and the category labels for non-numbers."""
    if _numeric(vals):
        return [float(v) for v in vals], None
    cats = list(dict.fromkeys(str(v) for v in vals))
    return [float(cats.index(str(v))) for v in vals], cats


#: a heat map labels at most this many cells per axis (every k-th beyond): more labels than
#: that overlap at the figure's size (7 x 5 in), and each costs drawing time
CELL_TICKS_X = 16
CELL_TICKS_Y = 20


def _cell_ticks(n: int, limit: int) -> list[int]:
    """Indices of the cells that get a tick label: all ``n`` up to ``limit``, else every k-th
    from the first (k = ceil(n / limit))."""
    return list(range(0, n, -(-n // limit) if n > limit else 1))


def _finite(v: Any) -> bool:
    return isinstance(v, int | float) and math.isfinite(v)


def _save(fig: Any, path: str | Path, dpi: int = 100) -> Path:
    from robotfb.plots import save

    return save(fig, path, dpi)


def plot_sweep(
    rows: Sequence[dict[str, Any]],
    keys: Sequence[str],
    metric: str,
    path: str | Path,
    *,
    log_keys: Sequence[str] = (),
    grid: bool = True,
    pose: bool = False,
    transient: float | None = None,
) -> Path:
    """Draw :func:`figure_sweep` into ``path``."""
    fig = figure_sweep(
        rows, keys, metric, log_keys=log_keys, grid=grid, pose=pose, transient=transient
    )
    return _save(fig, path)


def figure_sweep(
    rows: Sequence[dict[str, Any]],
    keys: Sequence[str],
    metric: str,
    *,
    log_keys: Sequence[str] = (),
    grid: bool = True,
    pose: bool = False,
    transient: float | None = None,
) -> Any:
    """A curve of ``metric`` over one varied key, or a map over two (``transient``: the end
    of the transient of the windowed metrics, s, for their label).

    Two keys of a grid give a heatmap (the mean over seeds of completed runs per cell, log
    colour scale; at most :data:`CELL_TICKS_X` x :data:`CELL_TICKS_Y` cells labelled, every
    k-th beyond), other samples a scatter coloured the same way. Runs that stopped are red
    crosses (a cell with any stopped seed gets one), refused runs grey squares.
    """
    plt = _plt()
    from matplotlib.colors import LogNorm

    if len(keys) not in (1, 2):
        raise ValueError("--plot needs one or two varied keys")
    pose = pose or any("max_abs_e_position" in r for r in rows)  # a pose task's split metrics
    ok = [r for r in rows if r["status"] == "completed" and _finite(r.get(metric))]
    bad = [r for r in rows if r["status"] == "stopped"]
    refused = [r for r in rows if r["status"] == "refused"]
    fig, ax = plt.subplots(figsize=(7, 5), layout="constrained")
    if len(keys) == 1:
        k = keys[0]
        xs, cats = _axis([r[k] for r in rows])
        pos = {id(r): x for r, x in zip(rows, xs, strict=True)}
        cells: dict[float, list[float]] = {}
        for r in ok:
            cells.setdefault(pos[id(r)], []).append(r[metric])
        xm = sorted(cells)
        ax.plot([pos[id(r)] for r in ok], [r[metric] for r in ok], ".", alpha=0.4, color="C0")
        ax.plot(xm, [sum(cells[x]) / len(cells[x]) for x in xm], "-o", color="C0", label="mean")
        y0 = min((r[metric] for r in ok if r[metric] > 0), default=1.0)
        if bad:
            ax.plot([pos[id(r)] for r in bad], [y0] * len(bad), "rx", ms=9, label="stopped")
        if refused:
            ax.plot([pos[id(r)] for r in refused], [y0] * len(refused), "s", color="0.6",
                    label="refused")  # fmt: skip
        if all(r[metric] > 0 for r in ok):
            ax.set_yscale("log")
        if k in log_keys:
            ax.set_xscale("log")
        if cats:
            ax.set_xticks(range(len(cats)), cats)
        ax.set(xlabel=label(k), ylabel=label(metric, pose=pose, transient=transient))
        legend_outside(ax, fontsize=8)
        ax.grid(True, alpha=0.3)
    else:
        kx, ky = keys
        xs, xc = _axis([r[kx] for r in rows])
        ys, yc = _axis([r[ky] for r in rows])
        pos = {id(r): (x, y) for r, x, y in zip(rows, xs, ys, strict=True)}
        vals = [r[metric] for r in ok if r[metric] > 0]
        norm = LogNorm(min(vals), max(vals)) if vals and min(vals) < max(vals) else None
        if grid:
            ux, uy = sorted(set(xs)), sorted(set(ys))
            import numpy as np

            Z = np.full((len(uy), len(ux)), np.nan)
            acc: dict[tuple[float, float], list[float]] = {}
            for r in ok:
                acc.setdefault(pos[id(r)], []).append(r[metric])
            for (x, y), v in acc.items():
                Z[uy.index(y), ux.index(x)] = sum(v) / len(v)
            img = ax.imshow(Z, origin="lower", aspect="auto", norm=norm, cmap="viridis")
            ix = {x: i for i, x in enumerate(ux)}
            iy = {y: i for i, y in enumerate(uy)}
            xl, yl = xc or [f"{x:.3g}" for x in ux], yc or [f"{y:.3g}" for y in uy]
            tx, ty = _cell_ticks(len(ux), CELL_TICKS_X), _cell_ticks(len(uy), CELL_TICKS_Y)
            ax.set_xticks(tx, [xl[i] for i in tx], rotation=45)
            ax.set_yticks(ty, [yl[i] for i in ty])
            place = lambda r: (ix[pos[id(r)][0]], iy[pos[id(r)][1]])
        else:
            img = ax.scatter(
                [pos[id(r)][0] for r in ok], [pos[id(r)][1] for r in ok],
                c=[r[metric] for r in ok], norm=norm, cmap="viridis", s=25,
            )  # fmt: skip
            if kx in log_keys:
                ax.set_xscale("log")
            if ky in log_keys:
                ax.set_yscale("log")
            place = lambda r: pos[id(r)]
        name = label(metric, pose=pose, transient=transient)
        cbar = fig.colorbar(img, ax=ax, label=f"{name}, mean over seeds")
        from matplotlib.ticker import FuncFormatter, NullFormatter

        plain = FuncFormatter(lambda v, _: f"{v:.3g}")  # 0.25, not 2.5x10^-1
        cbar.ax.yaxis.set_major_formatter(plain)
        narrow = norm is not None and norm.vmax < 10 * norm.vmin  # no decade: label the minors
        cbar.ax.yaxis.set_minor_formatter(plain if narrow else NullFormatter())
        if bad:
            pts = [place(r) for r in bad]
            ax.plot([a for a, _ in pts], [b for _, b in pts], "rx", ms=10, mew=2, label="stopped")
        if refused:
            pts = [place(r) for r in refused]
            ax.plot([a for a, _ in pts], [b for _, b in pts], "s", color="0.6", label="refused")
        if bad or refused:  # below the figure: a legend inside would cover a cell
            handles, names = ax.get_legend_handles_labels()
            fig.legend(handles, names, loc="outside lower center", ncol=2, fontsize=8)
        ax.set(xlabel=label(kx), ylabel=label(ky))
    n_bad = len(bad)
    ax.set_title(
        f"{label(metric, pose=pose, transient=transient)}\n{len(ok)} completed, {n_bad} "
        f"stopped, {len(refused)} refused",
        fontsize=10,
    )
    return fig


def plot_tune(tuned: Any, path: str | Path) -> Path:
    """Draw :func:`figure_tune` into ``path``."""
    return _save(figure_tune(tuned), path)


def figure_tune(tuned: Any) -> Any:
    """The optimisation history (every objective per trial, failed trials marked, the best so
    far for one objective) and, for two objectives, the Pareto front (every front point)."""
    plt = _plt()
    from optuna.trial import TrialState

    trials = tuned.study.get_trials(deepcopy=False)
    done = [t for t in trials if t.state == TrialState.COMPLETE]
    failed = [t for t in trials if t.state == TrialState.FAIL]
    feas = {t.number for t in tuned.feasible()}
    m = tuned.metrics
    ncol = len(m) + (1 if len(m) == 2 else 0)
    fig, axes = plt.subplots(1, ncol, figsize=(5.5 * ncol, 4.2), layout="constrained")
    axes = [axes] if ncol == 1 else list(axes)
    for j, name in enumerate(m):
        ax = axes[j]
        ok = [t for t in done if t.number in feas]
        inf = [t for t in done if t.number not in feas]
        ax.plot([t.number for t in ok], [t.values[j] for t in ok], "o", ms=4, label="trial")
        if inf:
            ax.plot([t.number for t in inf], [t.values[j] for t in inf], "o", ms=4,
                    color="0.6", label="fails check-gains")  # fmt: skip
        if len(m) == 1 and ok:
            best, xs, ys = math.inf, [], []
            for t in sorted(ok, key=lambda t: t.number):
                best = min(best, t.values[0])
                xs.append(t.number)
                ys.append(best)
            ax.step(xs, ys, where="post", color="C1", label="best so far")
        vals = [t.values[j] for t in done]
        if failed and vals:
            y0 = min(v for v in vals)
            ax.plot([t.number for t in failed], [y0] * len(failed), "rx", label="stopped")
        if vals and all(v > 0 for v in vals):
            ax.set_yscale("log")
        ax.set(xlabel="trial", ylabel=label(name), title=f"history: {label(name)}")
        ax.title.set_fontsize(9)
        ax.grid(True, alpha=0.3)
        legend_outside(ax, fontsize=8)
    if len(m) == 2:
        ax = axes[-1]
        ax.plot([t.values[0] for t in done], [t.values[1] for t in done], "o", ms=4,
                color="0.7", label="trials")  # fmt: skip
        front = sorted(tuned.best(), key=lambda t: t.values[0])
        ax.plot([t.values[0] for t in front], [t.values[1] for t in front], "o-", color="C3",
                label=f"Pareto front ({len(front)} points)")  # fmt: skip
        ax.set(xlabel=label(m[0]), ylabel=label(m[1]), title="Pareto front")
        if all(t.values[0] > 0 for t in done):
            ax.set_xscale("log")
        if all(t.values[1] > 0 for t in done):
            ax.set_yscale("log")
        ax.grid(True, alpha=0.3)
        legend_outside(ax, fontsize=8)
    fig.suptitle(f"tuning: {len(trials)} trials, {len(done)} completed, {len(failed)} failed")
    return fig


def plot_roa(reg: Any, path: str | Path) -> Path:
    """Draw :func:`figure_roa` into ``path``."""
    return _save(figure_roa(reg), path)


def _log_ticks(ax: Any, values: Any) -> None:
    """A log x axis whose tick labels do not collide: short plain numbers (``30``, not
    ``3x10^1``) on major ticks only, as many per decade as the span leaves room for."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    pos = [float(v) for v in values if _finite(v) and v > 0]
    ax.set_xscale("log")
    span = max(pos) / min(pos) if pos else 1e3
    subs = (1.0, 2.0, 3.0, 5.0) if span < 3 else (1.0, 2.0, 5.0) if span < 10 else (1.0,)
    ax.xaxis.set_major_locator(LogLocator(base=10, subs=subs, numticks=12))
    ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:.3g}"))
    ax.xaxis.set_minor_formatter(NullFormatter())


def figure_roa(reg: Any) -> Any:
    """The samples in the plane of the first two sampled coordinates (e.g. qt1(0), qt2(0)),
    coloured by class, and the classes against ||z(0)|| with the empirical and theorem radii."""
    plt = _plt()
    import numpy as np

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11.5, 4.8), layout="constrained")
    xy, names = np.asarray(reg.plane), reg.plane_labels
    style = {
        "converged": dict(color="C2", marker="o", label="converged"),
        "bounded": dict(color="C1", marker="s", label="bounded, not converged"),
        "stopped": dict(color="C3", marker="x", label="stopped"),
        "refused": dict(color="0.6", marker="^", label="refused"),
        "failed": dict(color="k", marker="v", label="failed (a plugin)"),
    }
    st = np.array(reg.status)
    z0 = np.asarray(reg.z0)
    for s, kw in style.items():
        m = st == s
        if m.any():
            ax.scatter(xy[m, 0], xy[m, 1], s=18, linewidths=1.2, **kw)
            bx.scatter(z0[m], np.full(m.sum(), list(style).index(s)), s=18, **kw)
    ax.set(xlabel=label(names[0]), ylabel=label(names[1]), title="initial errors by outcome")
    ax.grid(True, alpha=0.3)
    legend_outside(ax, fontsize=8)
    r_ok, _ = reg.radius()
    bx.axvline(r_ok, color="C2", ls="--", label=f"empirical radius {r_ok:.3g}")
    if reg.theorem_radius is not None:
        bx.axvline(reg.theorem_radius, color="k", ls=":",
                   label=f"theorem R {reg.theorem_radius:.3g} ({reg.theorem_verdict})")  # fmt: skip
    bx.set_yticks(range(len(style)), list(style))
    bx.set(xlabel="||z(0)||", title="outcome against ||z(0)||")
    marks = [r_ok, reg.theorem_radius] if reg.theorem_radius is not None else [r_ok]
    _log_ticks(bx, [*list(z0), *marks])
    bx.grid(True, alpha=0.3)
    legend_outside(bx, fontsize=8)
    return fig
