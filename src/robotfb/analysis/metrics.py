"""Metrics of a run, shared by the tables and ``--json``.

Norms are Euclidean over the task (``|e|``, m) or joint (``|qt|``, rad) vector at each sample;
RMS values are over samples (uniform sampling).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from robotfb.sim.result import SimResult


def _rms(a: np.ndarray) -> float:
    return float(np.sqrt(np.mean(a**2))) if a.size else float("nan")


def _norms(a: np.ndarray) -> np.ndarray:
    """Euclidean norm of every row (3x faster than ``np.linalg.norm(a, axis=1)`` for the
    narrow (samples, n) series, which matters for sweeps of thousands of runs)."""
    return np.sqrt(np.einsum("ij,ij->i", a, a))


def compute_metrics(res: SimResult, tail: float = 10.0, transient: float = 10.0) -> dict[str, Any]:
    """Tracking, observation and effort metrics of a run.

    Parameters
    ----------
    res : SimResult
        The run.
    tail : float
        Length of the final window for ``rms_abs_e_tail``, s (default: the last 10 s).
    transient : float
        End of the transient window for ``rms_abs_e_transient`` / ``rms_abs_e_rest``, s.

    Returns
    -------
    dict
        ``max_abs_e`` / ``final_abs_e`` / ``rms_abs_e_tail`` (m), ``max_abs_qt`` /
        ``final_abs_qt`` (rad), ``rms_velocity_error`` (rad/s, RMS of |qh' - q'|),
        ``max_velocity_error`` (rad/s), ``rms_abs_e_transient`` and ``rms_abs_e_rest`` (m, RMS
        of |e| before and after ``transient`` s; NaN when the run does not reach it),
        ``max_abs_tau`` (N m, largest element), ``rms_tau`` (N m, RMS of |tau|),
        ``tau_tv_per_s`` (N m/s: total variation sum_k |tau_k+1 - tau_k|_1 per simulated
        second, a chattering measure),
        ``wall_time`` (s), ``real_time_factor`` and the run's status.
    """
    if res.t.size == 0:
        return {
            "samples": 0,
            "completed": res.completed,
            "stop_time": res.stop_time,
            "stop_cause": res.stop_cause,
        }
    e = _norms(res.e)
    qt = _norms(res.q - res.qh)
    ve = _norms(res.dqh - res.dq)
    tau_n = _norms(res.tau)
    t_end = float(res.t[-1])
    window = res.t >= t_end - tail
    sim_time = t_end
    return {
        "samples": int(res.t.size),
        "simulated_time": sim_time,
        "max_abs_e": float(e.max()),
        "final_abs_e": float(e[-1]),
        "rms_abs_e_tail": _rms(e[window]),
        "tail_window": float(tail),
        "max_abs_qt": float(qt.max()),
        "final_abs_qt": float(qt[-1]),
        "rms_velocity_error": _rms(ve),
        "max_velocity_error": float(ve.max()),
        "rms_abs_e_transient": _rms(e[res.t < transient]),
        "rms_abs_e_rest": _rms(e[res.t >= transient]),
        "tau_tv_per_s": (
            float(np.abs(np.diff(res.tau, axis=0)).sum() / sim_time) if sim_time > 0 else 0.0
        ),
        "max_abs_tau": float(np.abs(res.tau).max()),
        "rms_tau": _rms(tau_n),
        "wall_time": float(res.wall_time),
        "real_time_factor": float(sim_time / res.wall_time) if res.wall_time > 0 else float("nan"),
        "completed": bool(res.completed),
        "stop_time": res.stop_time,
        "stop_cause": res.stop_cause,
    }
