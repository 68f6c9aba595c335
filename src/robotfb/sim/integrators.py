"""Fixed-step integrators of the plant ``q'' = accel(q, q', tau)`` with tau held (ZOH).

One kernel each, over a robot family's ``base`` and ``accel`` kernels (see
:data:`robotfb.kernels.Family`); ``accel`` evaluates the dynamics at ``q + dq`` from the step's
base ``q`` (so a family can reuse terms computed at q for the stages). Both return False when a
stage's forward dynamics failed (M not positive definite), leaving q and q' unchanged. ``S`` is
an :func:`integrator_work` array.
"""

from __future__ import annotations

import numpy as np

from robotfb.kernels import kernel

RK4, EULER = 0, 1
INTEGRATORS = {"rk4": RK4, "euler": EULER}
#: rows of the integrators' scratch (one (9, n) array): the stage accelerations k1..k4, stage
#: velocities v2..v4, the stage's offset d of q, and zeros
K1, K2, K3, K4, V2, V3, V4, D, ZERO = range(9)


def integrator_work(n: int) -> np.ndarray:
    """Scratch of the integrators for ``n`` joints, (9, n) (rows :data:`K1` ... :data:`ZERO`)."""
    return np.zeros((9, n))


@kernel(inline="always")
def rk4(fam, P, W, q, v, tau, h, S):
    """One classical Runge-Kutta step of size ``h`` (s) in place; local error O(h^5)."""
    n = q.size
    fam.base(P, W, q)
    ok = True
    for s in range(4):  # one accel call site for the four stages (numba compiles each site)
        if s == 0:
            d, vs, k = S[ZERO], v, S[K1]
        elif s == 1:
            for i in range(n):
                S[V2, i] = v[i] + 0.5 * h * S[K1, i]
                S[D, i] = 0.5 * h * v[i]
            d, vs, k = S[D], S[V2], S[K2]
        elif s == 2:
            for i in range(n):
                S[V3, i] = v[i] + 0.5 * h * S[K2, i]
                S[D, i] = 0.5 * h * S[V2, i]
            d, vs, k = S[D], S[V3], S[K3]
        else:
            for i in range(n):
                S[V4, i] = v[i] + h * S[K3, i]
                S[D, i] = h * S[V3, i]
            d, vs, k = S[D], S[V4], S[K4]
        if not fam.accel(P, W, q, d, vs, tau, k):
            ok = False
    if not ok:
        return False
    for i in range(n):
        q[i] = q[i] + (h / 6.0) * (v[i] + 2.0 * S[V2, i] + 2.0 * S[V3, i] + S[V4, i])
        v[i] = v[i] + (h / 6.0) * (S[K1, i] + 2.0 * S[K2, i] + 2.0 * S[K3, i] + S[K4, i])
    return True


@kernel(inline="always")
def euler(fam, P, W, q, v, tau, h, S):
    """One semi-implicit (symplectic) Euler step of size ``h`` (s) in place; for comparison."""
    fam.base(P, W, q)
    if not fam.accel(P, W, q, S[ZERO], v, tau, S[K1]):
        return False
    for i in range(q.size):
        v[i] = v[i] + h * S[K1, i]
        q[i] = q[i] + h * v[i]
    return True
