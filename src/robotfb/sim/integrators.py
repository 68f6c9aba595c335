"""Fixed-step integrators of the plant ``q'' = accel(q, q', tau)`` with tau held (ZOH).

One kernel each, over a robot family's ``base`` and ``accel`` kernels (see
:data:`robotfb.kernels.Family`); ``accel`` evaluates the dynamics at ``q + dq`` from the step's
base ``q`` (so a family can reuse terms computed at q for the stages). Both return False when a
stage's forward dynamics failed (M not positive definite), leaving q and q' unchanged. ``S`` is
an :data:`IntegratorWork`.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from robotfb.kernels import kernel

IntegratorWork = namedtuple("IntegratorWork", "k1 k2 k3 k4 v2 v3 v4 d zero")
RK4, EULER = 0, 1
INTEGRATORS = {"rk4": RK4, "euler": EULER}


def integrator_work(n: int) -> IntegratorWork:
    """Scratch arrays of the integrators for ``n`` joints."""
    return IntegratorWork(*(np.zeros(n) for _ in range(9)))


@kernel(inline="always")
def rk4(fam, P, W, q, v, tau, h, S):
    """One classical Runge-Kutta step of size ``h`` (s) in place; local error O(h^5)."""
    n = q.size
    fam.base(P, W, q)
    ok = True
    for s in range(4):  # one accel call site for the four stages (numba compiles each site)
        if s == 0:
            d, vs, k = S.zero, v, S.k1
        elif s == 1:
            for i in range(n):
                S.v2[i] = v[i] + 0.5 * h * S.k1[i]
                S.d[i] = 0.5 * h * v[i]
            d, vs, k = S.d, S.v2, S.k2
        elif s == 2:
            for i in range(n):
                S.v3[i] = v[i] + 0.5 * h * S.k2[i]
                S.d[i] = 0.5 * h * S.v2[i]
            d, vs, k = S.d, S.v3, S.k3
        else:
            for i in range(n):
                S.v4[i] = v[i] + h * S.k3[i]
                S.d[i] = h * S.v3[i]
            d, vs, k = S.d, S.v4, S.k4
        if not fam.accel(P, W, q, d, vs, tau, k):
            ok = False
    if not ok:
        return False
    for i in range(n):
        q[i] = q[i] + (h / 6.0) * (v[i] + 2.0 * S.v2[i] + 2.0 * S.v3[i] + S.v4[i])
        v[i] = v[i] + (h / 6.0) * (S.k1[i] + 2.0 * S.k2[i] + 2.0 * S.k3[i] + S.k4[i])
    return True


@kernel(inline="always")
def euler(fam, P, W, q, v, tau, h, S):
    """One semi-implicit (symplectic) Euler step of size ``h`` (s) in place; for comparison."""
    fam.base(P, W, q)
    if not fam.accel(P, W, q, S.zero, v, tau, S.k1):
        return False
    for i in range(q.size):
        v[i] = v[i] + h * S.k1[i]
        q[i] = q[i] + h * v[i]
    return True
