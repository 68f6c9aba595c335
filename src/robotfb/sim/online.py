"""Metrics accumulated online from every sample of a run (the recorded series may be
decimated): one kernel, :func:`update`, called by the driver at each sample.

The tail window of ``rms_abs_e_tail`` (half the run, at most 10 s:
:func:`robotfb.analysis.metrics.tail_window`) needs to know where the run ends; the driver
records the running sum of ``|e|^2`` with each recorded sample, so the window's sum is exact
when every sample is recorded and starts at the nearest recorded sample otherwise.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

from robotfb.kernels import kernel

#: the accumulators, in this order in ``Online.acc``: sample count, time of the last sample
#: (s), max and last |e| (m), sum |e|^2, max and last |qt| (rad), sum and max of |qh' - q'|^2 /
#: |qh' - q'| (rad/s), sums of |e|^2 and counts before / from ``transient`` s, total variation
#: of tau (N m), max |tau_i| and sum |tau|^2
FIELDS = (
    "count", "t_last", "max_e", "final_e", "sum_e2", "max_qt", "final_qt", "sum_ve2", "max_ve",
    "sum_e2_tr", "n_tr", "sum_e2_rest", "n_rest", "tv", "max_tau", "sum_tau2",
)  # fmt: skip
(COUNT, T_LAST, MAX_E, FINAL_E, SUM_E2, MAX_QT, FINAL_QT, SUM_VE2, MAX_VE, SUM_E2_TR, N_TR,
 SUM_E2_REST, N_REST, TV, MAX_TAU, SUM_TAU2) = range(len(FIELDS))  # fmt: skip
#: ``acc``: the accumulators (one array: a record's arrays each cost compile time), ``prev``:
#: the previous torque (n)
Online = namedtuple("Online", "acc prev")

TRANSIENT = 10.0  # s, the split of rms_abs_e_transient / rms_abs_e_rest


def online(n: int) -> Online:
    """Zeroed accumulators for n joints."""
    return Online(np.zeros(len(FIELDS)), np.zeros(n))


def values(O: Online) -> dict[str, float]:
    """The accumulators by name."""
    return {f: float(O.acc[i]) for i, f in enumerate(FIELDS)}


@kernel(inline="always")
def update(O, t, e, q, qh, v, qhd, tau, transient):
    """Add one sample (true task error ``e``, plant ``q, q'``, estimates ``qh, qh'``)."""
    A = O.acc
    e2 = 0.0
    for r in range(e.size):
        e2 += e[r] * e[r]
    qt2 = 0.0
    ve2 = 0.0
    tau2 = 0.0
    tv = 0.0
    tmax = A[MAX_TAU]
    for i in range(q.size):
        d = q[i] - qh[i]
        qt2 += d * d
        d = qhd[i] - v[i]
        ve2 += d * d
        tau2 += tau[i] * tau[i]
        tmax = max(tmax, abs(tau[i]))
        tv += abs(tau[i] - O.prev[i])
        O.prev[i] = tau[i]
    if A[COUNT] > 0:
        A[TV] += tv
    ae, aq, av = math.sqrt(e2), math.sqrt(qt2), math.sqrt(ve2)
    A[COUNT] += 1
    A[T_LAST] = t
    A[MAX_E] = max(A[MAX_E], ae)
    A[FINAL_E] = ae
    A[SUM_E2] += e2
    A[MAX_QT] = max(A[MAX_QT], aq)
    A[FINAL_QT] = aq
    A[SUM_VE2] += ve2
    A[MAX_VE] = max(A[MAX_VE], av)
    if t < transient:
        A[SUM_E2_TR] += e2
        A[N_TR] += 1
    else:
        A[SUM_E2_REST] += e2
        A[N_REST] += 1
    A[MAX_TAU] = tmax
    A[SUM_TAU2] += tau2
