"""Actuator dynamics between the controller's command and the plant: a first-order torque
bandwidth and a torque rate limit (``[plant] torque_time_constant``, ``torque_rate_limit``).

The applied torque ``tau_a`` follows the command ``tau_c`` (after saturation) through the lag
``T tau_a' = tau_c - tau_a`` with its rate bounded, ``|tau_a'| <= R``. The driver calls
:func:`actuate` once per plant step of ``h = dt / substeps`` seconds, with ``tau_c`` held
(ZOH), and the plant step applies the result::

    tau_a <- tau_a + clip((1 - exp(-h / T)) (tau_c - tau_a), -R h, R h)

the lag's exact step response over ``h`` (``T = 0``: no lag), its increment clipped to the
rate limit. ``tau_a`` starts at the first command (the actuator is in steady state at t = 0:
the driver's state holds NaN until then). The observers and the controller see the command
only: for them the actuator is unmodelled.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

from robotfb.kernels import kernel

#: ``a = exp(-h / T)`` (0 for no lag) and ``dmax = R h`` per joint (N m; inf: no rate limit)
ActuatorParams = namedtuple("ActuatorParams", "a dmax")


def actuator_params(time_constant: float, rate_limit: np.ndarray | None, n: int, h: float):
    """The :data:`ActuatorParams` of a lag ``time_constant`` (s, 0: none) and a rate limit
    (N m/s per joint, None: none) for plant steps of ``h`` seconds."""
    a = math.exp(-h / time_constant) if time_constant > 0 else 0.0
    if rate_limit is None:
        dmax = np.full(n, np.inf)
    else:
        dmax = np.asarray(rate_limit, float) * h
    return ActuatorParams(float(a), np.ascontiguousarray(dmax))


@kernel(inline="always")
def actuate(A, tau, ta):
    """One plant step of the actuator: ``ta`` (applied torque, N m) towards the command
    ``tau`` in place (a NaN ``ta`` starts at the command)."""
    for i in range(tau.size):
        if ta[i] != ta[i]:
            ta[i] = tau[i]
            continue
        d = (1.0 - A.a) * (tau[i] - ta[i])
        if d > A.dmax[i]:
            d = A.dmax[i]
        elif d < -A.dmax[i]:
            d = -A.dmax[i]
        ta[i] = ta[i] + d
