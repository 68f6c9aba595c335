"""Metrics accumulated online from every sample of a run (the recorded series may be
decimated): one kernel, :func:`update`, called by the driver at each sample.

The tail window of ``rms_abs_e_tail`` needs to know where the run ends; the driver records the
running sum of ``|e|^2`` with each recorded sample, so the window's sum is exact when every
sample is recorded and starts at the nearest recorded sample otherwise.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

from robotfb.kernels import kernel

#: accumulators (1-element arrays except ``prev``): sample count, time of the last sample (s),
#: max and last |e| (m), sum |e|^2, max and last |qt| (rad), sum and max of |qh' - q'|^2 /
#: |qh' - q'| (rad/s), sums of |e|^2 and counts before / from ``transient`` s, total variation
#: of tau (N m), max |tau_i| and sum |tau|^2, and the previous torque ``prev``.
Online = namedtuple(
    "Online",
    "count t_last max_e final_e sum_e2 max_qt final_qt sum_ve2 max_ve sum_e2_tr n_tr "
    "sum_e2_rest n_rest tv max_tau sum_tau2 prev",
)

TRANSIENT = 10.0  # s, the split of rms_abs_e_transient / rms_abs_e_rest


def online(n: int) -> Online:
    """Zeroed accumulators for n joints."""
    return Online(*(np.zeros(1) for _ in range(16)), np.zeros(n))


@kernel(inline="always")
def update(O, t, e, q, qh, v, qhd, tau, transient):
    """Add one sample (true task error ``e``, plant ``q, q'``, estimates ``qh, qh'``)."""
    e2 = 0.0
    for r in range(e.size):
        e2 += e[r] * e[r]
    qt2 = 0.0
    ve2 = 0.0
    tau2 = 0.0
    tv = 0.0
    tmax = O.max_tau[0]
    for i in range(q.size):
        d = q[i] - qh[i]
        qt2 += d * d
        d = qhd[i] - v[i]
        ve2 += d * d
        tau2 += tau[i] * tau[i]
        tmax = max(tmax, abs(tau[i]))
        tv += abs(tau[i] - O.prev[i])
        O.prev[i] = tau[i]
    if O.count[0] > 0:
        O.tv[0] += tv
    ae, aq, av = math.sqrt(e2), math.sqrt(qt2), math.sqrt(ve2)
    O.count[0] += 1
    O.t_last[0] = t
    O.max_e[0] = max(O.max_e[0], ae)
    O.final_e[0] = ae
    O.sum_e2[0] += e2
    O.max_qt[0] = max(O.max_qt[0], aq)
    O.final_qt[0] = aq
    O.sum_ve2[0] += ve2
    O.max_ve[0] = max(O.max_ve[0], av)
    if t < transient:
        O.sum_e2_tr[0] += e2
        O.n_tr[0] += 1
    else:
        O.sum_e2_rest[0] += e2
        O.n_rest[0] += 1
    O.max_tau[0] = tmax
    O.sum_tau2[0] += tau2
