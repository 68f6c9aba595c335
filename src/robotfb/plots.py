"""Figures of a run: the paper's Figs. 1-4 plus |e| on a log axis and the velocity estimate.

Panels (3 x 2): Fig. 1 e(t); |e(t)| on a log axis (convergence to 1e-5 m is invisible on a
linear one); Fig. 2 xd vs x with start markers; qh' and q' per joint; Fig. 3 qt(t); Fig. 4
tau(t). When the t = 0 transient dwarfs the rest (the paper's qh'(0) = 20 rad/s makes a 169 N m
torque spike), the main axes of Figs. 3-4 and of e(t) are scaled to the signal after the
transient and an inset shows the transient at full scale. The title names the robot, observer
and dt. Task axes are labelled as the task names them (x, z; pose: x y z and the rotation
vector rx ry rz). The format follows the file name: ``.png`` (``dpi``), ``.svg`` or ``.pdf``.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from robotfb.sim.result import SimResult

FORMATS = (".png", ".svg", ".pdf")
#: a transient whose peak exceeds this multiple of the later peak gets an inset
INSET_RATIO = 4.0
#: the transient window of the inset: this fraction of the run, at most TRANSIENT_MAX s
TRANSIENT_FRACTION = 0.05
TRANSIENT_MAX = 2.0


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


def _zoomed(ax: Any, t: np.ndarray, y: np.ndarray, labels: list[str], unit: str) -> None:
    """Plot columns of ``y`` against ``t``; when the transient's peak is far above the rest,
    scale the axes to the rest and show the transient in an inset."""
    for i, lab in enumerate(labels):
        ax.plot(t, y[:, i], lw=1, label=lab)
    t_end = _transient_end(t)
    late = t > t_end
    if t.size < 10 or late.sum() < 2:
        return
    peak_all = float(np.nanmax(np.abs(y))) if y.size else 0.0
    peak_late = float(np.nanmax(np.abs(y[late])))
    if not (np.isfinite(peak_all) and peak_late > 0 and peak_all > INSET_RATIO * peak_late):
        return
    lo, hi = float(np.nanmin(y[late])), float(np.nanmax(y[late]))
    pad = 0.08 * (hi - lo or abs(hi) or 1.0)
    ax.set_ylim(lo - pad, hi + pad)
    ins = ax.inset_axes((0.58, 0.56, 0.39, 0.4))
    early = t <= t_end
    for i in range(y.shape[1]):
        ins.plot(t[early], y[early, i], lw=1)
    ins.set_title(f"0-{t_end:g} s, full scale [{unit}]", fontsize=7)
    ins.tick_params(labelsize=6)
    ins.grid(True, alpha=0.3)
    ax.annotate(
        f"axes scaled to t > {t_end:g} s (peak {peak_all:.3g} {unit} in the inset)",
        (0.01, 0.01),
        xycoords="axes fraction",
        fontsize=7,
        color="0.35",
    )


def _path_axes(labels: list[str], xd: np.ndarray) -> tuple[int, int]:
    """The two position coordinates of the path plot: those the desired path moves most along."""
    pos = [i for i, lab in enumerate(labels) if not lab.startswith("r")] or list(range(len(labels)))
    if len(pos) <= 2:
        return (pos[0], pos[-1]) if len(pos) == 2 else (0, min(1, xd.shape[1] - 1))
    span = np.ptp(xd[:, pos], axis=0) if xd.size else np.zeros(len(pos))
    a, b = sorted(np.argsort(span)[-2:])
    return pos[a], pos[b]


def plot_run(res: SimResult, path: str | Path, dpi: int = 110) -> Path:
    """Draw the run's figures (module docstring) into ``path`` (.png, .svg or .pdf)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = Path(path)
    if p.suffix.lower() not in FORMATS:
        raise ValueError(f"{p}: a figure is a .png, .svg or .pdf file")
    p.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(3, 2, figsize=(12, 11.5), layout="constrained")
    t = res.t
    n = res.q.shape[1]
    labels = task_labels(res)
    pose = any(lab.startswith("r") for lab in labels)
    e_unit = "m; rad for rx ry rz" if pose else "m"
    joints = [str(i + 1) for i in range(n)]
    # Fig. 1 and |e| on a log axis
    _zoomed(ax[0, 0], t, res.e, [f"e_{lab}" for lab in labels], e_unit)
    ax[0, 0].set(title="Fig. 1  task error e(t)", xlabel="time [s]", ylabel=f"e [{e_unit}]")
    ne = np.linalg.norm(res.e, axis=1)
    pos = ne > 0
    ax[0, 1].semilogy(t[pos], ne[pos], lw=1, color="C0", label="|e|")
    if pose:
        np_ = np.linalg.norm(res.e[:, :3], axis=1)
        ax[0, 1].semilogy(t[np_ > 0], np_[np_ > 0], lw=0.8, color="C1", label="|e| position [m]")
    ax[0, 1].set(title="|e(t)|, log axis", xlabel="time [s]", ylabel=f"|e| [{e_unit}]")
    if pos.any():  # an exact e(0) = 0 start would stretch the axis to 1e-16
        top = float(ne[pos].max())
        ax[0, 1].set_ylim(max(float(ne[pos].min()), top * 1e-9) / 2, top * 2)
    # Fig. 2: the path, with start markers
    a, b = _path_axes(labels, res.xd)
    if res.x.shape[1] > max(a, b):
        ax[1, 0].plot(res.xd[:, a], res.xd[:, b], "--", color="C1", lw=1.2, label="desired xd")
        ax[1, 0].plot(res.x[:, a], res.x[:, b], color="C0", lw=1, label="end-effector x")
        if t.size:
            ax[1, 0].plot(res.x[0, a], res.x[0, b], "o", color="C0", ms=6, label="x(0)")
            ax[1, 0].plot(res.xd[0, a], res.xd[0, b], "s", mfc="none", color="C1", label="xd(0)")
    ax[1, 0].set(title="Fig. 2  xd vs x", xlabel=f"{labels[a]} [m]", ylabel=f"{labels[b]} [m]")
    ax[1, 0].set_aspect("equal", adjustable="datalim")
    # velocity estimate: qh' (dashed) against q' (solid)
    for i in range(n):
        (line,) = ax[1, 1].plot(t, res.dq[:, i], lw=1, label=f"q'{joints[i]}")
        ax[1, 1].plot(t, res.dqh[:, i], "--", lw=0.9, color=line.get_color(), label=f"qh'{i + 1}")
    _rescale_after_transient(ax[1, 1], t, np.hstack([res.dq, res.dqh]))
    ax[1, 1].set(
        title="velocity: q' (solid) and its estimate qh' (dashed)",
        xlabel="time [s]",
        ylabel="[rad/s]",
    )
    # Figs. 3 and 4
    _zoomed(ax[2, 0], t, res.q - res.qh, [f"qt{j}" for j in joints], "rad")
    ax[2, 0].set(title="Fig. 3  observation error qt(t)", xlabel="time [s]", ylabel="qt [rad]")
    _zoomed(ax[2, 1], t, res.tau, [f"tau{j}" for j in joints], "N m")
    ax[2, 1].set(title="Fig. 4  control torque tau(t)", xlabel="time [s]", ylabel="tau [N m]")
    for a_ in ax.flat:
        a_.grid(True, which="both", alpha=0.3)
        handles, _ = a_.get_legend_handles_labels()
        if handles:
            a_.legend(loc="lower right" if a_ is not ax[1, 0] else "best", fontsize=7, ncol=2)
    fig.suptitle(title(res), color="black" if res.completed else "red")
    fig.savefig(p, dpi=dpi)
    plt.close(fig)
    return p


def _rescale_after_transient(ax: Any, t: np.ndarray, y: np.ndarray) -> None:
    t_end = _transient_end(t)
    late = t > t_end
    if late.sum() < 2 or not np.all(np.isfinite(y[late])):
        return
    peak_all, peak_late = float(np.max(np.abs(y))), float(np.max(np.abs(y[late])))
    if peak_late > 0 and peak_all > INSET_RATIO * peak_late:
        lo, hi = float(y[late].min()), float(y[late].max())
        pad = 0.08 * (hi - lo or 1.0)
        ax.set_ylim(lo - pad, hi + pad)
        ax.annotate(
            f"axes scaled to t > {t_end:g} s (peak {peak_all:.3g} rad/s at the start)",
            (0.01, 0.01),
            xycoords="axes fraction",
            fontsize=7,
            color="0.35",
        )
