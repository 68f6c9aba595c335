"""Metrics of a run, shared by the tables and ``--json``.

Norms are Euclidean over the task (``|e|``, m) or joint (``|qt|``, rad) vector at each sample;
RMS values are over samples (uniform sampling). On a pose task ``|e|`` mixes m (x y z) and rad
(the rotation vector): :func:`pose_metrics` reports the two parts apart.

The tail window of ``rms_abs_e_tail`` fits the run: by default it is the last
:data:`TAIL_FRACTION` (half) of the simulated time, at most :data:`TAIL_MAX` (10 s), so a
60 s run is judged on its last 10 s and a 3 s run on its last 1.5 s; a window asked for is cut
to the run. Every metrics dict names its window (``tail_window``, s).
"""

from __future__ import annotations

import math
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


def _status(res: SimResult) -> dict[str, Any]:
    """How the run ended."""
    done = bool(res.completed)
    return {"completed": done, "stop_time": res.stop_time, "stop_cause": res.stop_cause}


_TRANSIENT = 10.0  # robotfb.sim.online.TRANSIENT
#: the default tail window: this fraction of the simulated time ...
TAIL_FRACTION = 0.5
#: ... and at most this long, s (the paper's 60 s run: its last 10 s)
TAIL_MAX = 10.0


def tail_window(simulated_time: float, tail: float | None = None) -> float:
    """The tail window of a run, s: ``tail`` (default ``min(TAIL_MAX, TAIL_FRACTION * T)``),
    never longer than the simulated time ``T``."""
    T = max(float(simulated_time), 0.0)
    if tail is None:
        return min(TAIL_MAX, TAIL_FRACTION * T)
    return min(float(tail), T)


def _from_online(res: SimResult, tail: float) -> dict[str, Any]:
    """The metrics from the driver's online accumulators (every sample counted); the tail
    window starts at the first recorded sample inside it."""
    o = res.online
    assert o is not None
    cnt = int(o["count"])
    if cnt == 0:
        return {"samples": 0, **_status(res)}
    t_end = o["t_last"]
    tail = tail_window(t_end, tail)
    j0 = int(np.searchsorted(res.t, t_end - tail, side="left"))
    if res.e2_cumulative is not None and j0 < res.t.size:
        e2_j0 = float(np.sum(res.e[j0] ** 2))
        tail_sum = o["sum_e2"] - (float(res.e2_cumulative[j0]) - e2_j0)
        tail_n = cnt - int(res.k_recorded[j0])  # type: ignore[index]
        rms_tail = math.sqrt(max(tail_sum, 0.0) / tail_n)
    else:
        rms_tail = float("nan")

    def rms(s: float, c: float) -> float:
        return math.sqrt(s / c) if c > 0 else float("nan")

    return {
        "samples": cnt,
        "simulated_time": t_end,
        "max_abs_e": o["max_e"],
        "final_abs_e": o["final_e"],
        "rms_abs_e_tail": rms_tail,
        "tail_window": float(tail),
        "max_abs_qt": o["max_qt"],
        "final_abs_qt": o["final_qt"],
        "rms_velocity_error": rms(o["sum_ve2"], cnt),
        "max_velocity_error": o["max_ve"],
        "rms_abs_e_transient": rms(o["sum_e2_tr"], o["n_tr"]),
        "rms_abs_e_rest": rms(o["sum_e2_rest"], o["n_rest"]),
        "tau_tv_per_s": o["tv"] / t_end if t_end > 0 else 0.0,
        "max_abs_tau": o["max_tau"],
        "rms_tau": rms(o["sum_tau2"], cnt),
        "wall_time": float(res.wall_time),
        "real_time_factor": float(t_end / res.wall_time) if res.wall_time > 0 else float("nan"),
        **_status(res),
    }


def _pose_task(res: SimResult) -> bool:
    task = str((res.settings.get("robot parameters") or {}).get("task", ""))
    return task.startswith("pose") and res.e.ndim == 2 and res.e.shape[1] == 6


def pose_metrics(res: SimResult, tail: float | None = None) -> dict[str, float]:
    """A pose task's |e| split into position (m, rows x y z) and orientation (rad, rows rx ry
    rz) parts: ``max_abs_e_position``, ``final_abs_e_position``, ``rms_abs_e_tail_position``
    and the same ``*_orientation``, from the recorded samples. Empty for other tasks, whose
    |e| is in m alone."""
    if not _pose_task(res) or res.t.size == 0:
        return {}
    tail = tail_window(float(res.t[-1]), tail)
    window = res.t >= float(res.t[-1]) - tail
    out: dict[str, float] = {}
    for part, rows in (("position", slice(0, 3)), ("orientation", slice(3, 6))):
        e = _norms(np.ascontiguousarray(res.e[:, rows]))
        out[f"max_abs_e_{part}"] = float(e.max())
        out[f"final_abs_e_{part}"] = float(e[-1])
        out[f"rms_abs_e_tail_{part}"] = _rms(e[window])
    return out


def compute_metrics(
    res: SimResult, tail: float | None = None, transient: float = 10.0
) -> dict[str, Any]:
    """Tracking, observation and effort metrics of a run.

    Parameters
    ----------
    res : SimResult
        The run.
    tail : float or None
        Length of the final window for ``rms_abs_e_tail``, s (default: half the run, at most
        10 s: :func:`tail_window`); cut to the run's length.
    transient : float
        End of the transient window for ``rms_abs_e_transient`` / ``rms_abs_e_rest``, s.

    Returns
    -------
    dict
        ``max_abs_e`` / ``final_abs_e`` / ``rms_abs_e_tail`` (m), ``tail_window`` (s, the
        window of ``rms_abs_e_tail``), ``max_abs_qt`` /
        ``final_abs_qt`` (rad), ``rms_velocity_error`` (rad/s, RMS of |qh' - q'|),
        ``max_velocity_error`` (rad/s), ``rms_abs_e_transient`` and ``rms_abs_e_rest`` (m, RMS
        of |e| before and after ``transient`` s; NaN when the run does not reach it),
        ``max_abs_tau`` (N m, largest element), ``rms_tau`` (N m, RMS of |tau|),
        ``tau_tv_per_s`` (N m/s: total variation sum_k |tau_k+1 - tau_k|_1 per simulated
        second, a chattering measure),
        ``wall_time`` (s), ``real_time_factor`` and the run's status. For a pose task the |e|
        norms mix m and rad; :func:`pose_metrics` adds the position (m) and orientation (rad)
        parts apart.
    """
    if res.online is not None and transient == _TRANSIENT:
        return {**_from_online(res, tail), **pose_metrics(res, tail)}
    if res.t.size == 0:
        return {"samples": 0, **_status(res)}
    e = _norms(res.e)
    qt = _norms(res.q - res.qh)
    ve = _norms(res.dqh - res.dq)
    tau_n = _norms(res.tau)
    t_end = float(res.t[-1])
    tail = tail_window(t_end, tail)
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
        **_status(res),
        **pose_metrics(res, tail),
    }
