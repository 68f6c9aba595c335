"""The result of a run: time series, settings, how it ended."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from robotfb.robots.base import Array

SERIES = ("t", "q", "dq", "qh", "dqh", "x", "xd", "e", "tau")
SERIES_DOC = {
    "t": "time, s",
    "q": "joint position q, rad",
    "dq": "joint velocity q', rad/s (true, from the plant)",
    "qh": "observed joint position qh, rad",
    "dqh": "estimated joint velocity qh', rad/s",
    "x": "end-effector position x = f(q), m",
    "xd": "desired position xd, m",
    "e": "task error e = xd - x (23), m",
    "tau": "control torque (37), N m",
}


@dataclass
class SimResult:
    """Time series of one run (rows = samples) plus its settings and status.

    Attributes
    ----------
    t : ndarray, shape (m,)
        Sample times, s.
    q, dq, qh, dqh, x, xd, e, tau : ndarray, shape (m, n)
        See :data:`SERIES_DOC` for meanings and units.
    settings : dict
        Every setting of the run, the defaults and reconstructions included.
    completed : bool
        False when a stop rule ended the run early.
    stop_time, stop_cause : float or None, str or None
        When and why a stopped run ended.
    wall_time : float
        Wall-clock time of the simulation loop, s.
    online : dict or None
        Metrics accumulated from every sample by the driver (:mod:`robotfb.sim.online`), also
        when the series are decimated.
    e2_cumulative, k_recorded : ndarray or None
        The running sum of ``|e|^2`` and the sample index at each recorded row.
    dt : float or None
        The sample period, s.
    """

    t: Array
    q: Array
    dq: Array
    qh: Array
    dqh: Array
    x: Array
    xd: Array
    e: Array
    tau: Array
    settings: dict[str, Any] = field(default_factory=dict)
    completed: bool = True
    stop_time: float | None = None
    stop_cause: str | None = None
    wall_time: float = 0.0
    online: dict[str, float] | None = None
    e2_cumulative: Array | None = None
    k_recorded: Array | None = None
    dt: float | None = None
    #: the resolved run configuration (sections of plain values, as ``robotfb config`` writes)
    config: dict[str, Any] | None = None

    @property
    def simulated_time(self) -> float:
        """Simulated time actually covered, s."""
        if self.online is not None and self.online["count"] > 0:
            return self.online["t_last"]
        return float(self.t[-1]) if self.t.size else 0.0

    def metrics(self) -> dict[str, Any]:
        """The run's metrics (see :func:`robotfb.analysis.metrics.compute_metrics`)."""
        from robotfb.analysis.metrics import compute_metrics

        return compute_metrics(self)

    def columns(self) -> tuple[list[str], Array]:
        """Flat column names (``q1``, ``e2`` ...) and a (m, k) table of all series."""
        names, cols = ["t"], [self.t[:, None]]
        for key in SERIES[1:]:
            arr = getattr(self, key)
            names += [f"{key}{i + 1}" for i in range(arr.shape[1])]
            cols.append(arr)
        return names, np.hstack(cols)

    def to_pandas(self) -> Any:
        """The time series as a pandas DataFrame indexed by time.

        Returns
        -------
        pandas.DataFrame
            Index ``t`` (s); one column per flat series (``q1``, ``q2``, ``dq1``, ... as in a
            saved ``.csv``); ``df.attrs["units"]`` maps every column to its unit (``q1`` ->
            ``rad (m for prismatic joints)``), ``df.attrs["settings"]`` holds the run's
            settings and ``df.attrs["status"]`` how it ended.

        Raises
        ------
        ImportError
            Without pandas (``pip install 'robotfb[pandas]'``).
        """
        import pandas as pd

        from robotfb.runfile import column_units

        names, table = self.columns()
        df = pd.DataFrame(table[:, 1:], columns=names[1:], index=pd.Index(table[:, 0], name="t"))
        df.attrs["units"] = column_units(names)
        df.attrs["settings"] = self.settings
        df.attrs["status"] = {
            "completed": self.completed,
            "stop_time": self.stop_time,
            "stop_cause": self.stop_cause,
        }
        return df

    def __repr__(self) -> str:
        n = self.q.shape[1] if self.q.ndim == 2 else 0
        span = f"t = 0..{self.simulated_time:.4g} s" if self.t.size else "no samples"
        how = "completed" if self.completed else f"stopped: {self.stop_cause}"
        st = self.settings
        who = ", ".join(f"{k} {st[k]}" for k in ("robot", "observer") if k in st)
        return (
            f"SimResult({who + ', ' if who else ''}{self.t.size} samples, {span}, n = {n}, {how})"
        )

    def save(self, path: str | Path) -> Path:
        """Write the run as ``.csv`` (+ a ``.json`` sidecar), ``.npz`` or ``.parquet``, with
        its configuration, settings and units (:mod:`robotfb.runfile`).

        Raises
        ------
        ValueError
            For another extension.
        """
        from robotfb.runfile import save_run

        return save_run(self, path)

    @classmethod
    def load(cls, path: str | Path) -> SimResult:
        """A run saved by :meth:`save` (``.npz``, ``.csv`` or ``.parquet``)."""
        from robotfb.runfile import load_run

        return load_run(path)

    def plot(self, path: str | Path, dpi: int = 110) -> Path:
        """Draw the run's figures into ``path`` (.png, .svg or .pdf), see
        :func:`robotfb.plots.plot_run`."""
        from robotfb.plots import plot_run

        return plot_run(self, path, dpi=dpi)
