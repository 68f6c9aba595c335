"""The paper's four figures from a run: e(t), xd vs x, qt(t), tau(t) (Figs. 1-4)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pragma: no cover
    from robotfb.sim.result import SimResult


def plot_run(res: SimResult, path: str | Path, dpi: int = 110) -> Path:
    """Draw Figs. 1-4 of the paper for ``res`` into one PNG at ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(2, 2, figsize=(11, 8), layout="constrained")
    t = res.t
    n = res.q.shape[1]
    for i in range(n):
        ax[0, 0].plot(t, res.e[:, i], label=f"e{i + 1}")
        ax[1, 0].plot(t, res.q[:, i] - res.qh[:, i], label=f"qt{i + 1}")
        ax[1, 1].plot(t, res.tau[:, i], label=f"tau{i + 1}")
    e_unit = "e [m]" if res.e.shape[1] <= 3 else "e [m; rad for orientation]"
    ax[0, 0].set(title="Fig. 1  task error e(t)", xlabel="time [s]", ylabel=e_unit)
    ax[0, 1].plot(res.x[:, 0], res.x[:, 1], label="end-effector x")
    ax[0, 1].plot(res.xd[:, 0], res.xd[:, 1], "--", label="desired xd")
    ax[0, 1].set(title="Fig. 2  xd vs x", xlabel="x1 [m]", ylabel="x2 [m]")
    ax[0, 1].set_aspect("equal", adjustable="datalim")
    ax[1, 0].set(title="Fig. 3  observation error qt(t)", xlabel="time [s]", ylabel="qt [rad]")
    ax[1, 1].set(title="Fig. 4  control torque tau(t)", xlabel="time [s]", ylabel="tau [N m]")
    for a in ax.flat:
        a.grid(True, alpha=0.3)
        a.legend(loc="best", fontsize=8)
    if not res.completed:
        fig.suptitle(f"run stopped at t = {res.stop_time:.4g} s: {res.stop_cause}", color="red")
    fig.savefig(p, dpi=dpi)
    plt.close(fig)
    return p
