"""The paper's dynamic-model-free joint-velocity observer (24)-(25)::

    qh' = y + Ko1 qt + Kc q                                          (24)
    y'  = (Ko2 + I) qt + Ko3 Sgn(qt) - Kc J^{-1}(q)(xd' + alpha e)    (25)

with ``qt = q - qh`` (26). The velocity estimate the controller uses is ``qh'`` from (24).

Discretisation at the sample period ``dt`` (this project's choice; the paper is continuous).
With ``qh'_k = y_k + Ko1 qt_k + Kc q_k`` (24) the estimate given to the controller at sample k:

- ``implicit`` (default): forward Euler of (25) with the set-valued ``Sgn`` taken implicitly,
  and a position update consistent with it::

      y_{k+1}  = y_k + dt ((Ko2 + I) qt_k + Ko3 sigma_k - Kc w_k)
      qh_{k+1} = qh_k + dt qh'_k + dt^2 ((Ko2 + I) qt_k + Ko3 sigma_k)
      sigma_k in Sgn(qt_k - dt^2 ((Ko2 + I) qt_k + Ko3 sigma_k))
              = clip((1 - dt^2 (Ko2 + 1)) qt_k / (dt^2 Ko3), -1, 1)

  i.e. ``sigma_k`` is the sign of the *predicted* next error ``q_k + dt qh'_k - qh_{k+1}``
  (implicit Euler of a sign term, Acary & Brogliato, Syst. Control Lett. 59, 2010). This
  removes the numerical chattering of an explicit ``Sgn`` (a limit cycle of ~1e-4 rad in qt at
  1 kHz for the paper's gains), and it is exact for constant-velocity motion: for
  ``q_k = v k dt`` (and ``w = v``) the fixed point has ``qh'_k = v``, no lag.
- ``euler``: forward Euler of (24)-(25), explicit ``Sgn(qt_k)``; also unbiased for ramps,
  but chatters.
- ``zoh``: the measured q, ``Sgn(qt_k)`` and ``w_k`` held over the sample and the linear
  observer integrated exactly, ``z+ = Ad z + Bd f`` (Van Loan). Stable for any ``dt``, but
  holding ``q`` lags it by ``dt/2``, a velocity-estimate bias of ``(Ko1 + Kc) q' dt / 2``
  that the controller turns into a task-error floor (~1e-3 m at 1 kHz in the paper scenario).
"""

from __future__ import annotations

from collections import namedtuple
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from robotfb.context import BuildContext
from robotfb.kernels import ObserverKernels, kernel
from robotfb.observers.base import Array, KernelObserver, init_given

IMPLICIT, EULER, ZOH = 0, 1, 2
_MODES = {"implicit": IMPLICIT, "euler": EULER, "zoh": ZOH}

#: ``mode`` (IMPLICIT, EULER, ZOH), ``dt`` (s), ``dt2 = dt^2``, per joint ``Ko1``, ``Ko2p1 =
#: Ko2 + 1``, ``Ko3``, ``Kc``, ``pred = 1 - dt^2 (Ko2 + 1)``, and the discrete linear part
#: ``z+ = Ad z + Bd f`` (euler, zoh) of ``z = [qh; y]``.
ModelFreeParams = namedtuple("ModelFreeParams", "mode dt dt2 Ko1 Ko2p1 Ko3 Kc pred Ad Bd")


class ModelFreeOptions(BaseModel):
    """Options of the paper's observer (its gains are the run's Ko1, Ko2, Ko3, Kc, alpha)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    discretization: Literal["implicit", "euler", "zoh"] = Field(
        "implicit",
        description="implicit: Euler with implicit Sgn (default); euler: explicit Sgn; "
        "zoh: exact for held inputs (biased)",
    )
    start: Literal["given", "at-rest"] | None = Field(
        None,
        description="initial state: given (qh0, y0) or at-rest (qh(0) = q(0), y(0) = -Kc q(0)); "
        "unset: [initial] observer_init",
    )
    qh0: float | tuple[float, ...] | None = Field(
        None, description="qh(0), rad (scalar or per joint); unset: [initial] qh0 (default 0)"
    )
    y0: float | tuple[float, ...] | None = Field(
        None, description="y(0), rad/s (scalar or per joint); unset: [initial] y0 (default 0)"
    )


@kernel
def step(P, st, inp, qh, qhd, work):
    """(24)-(26) at this sample and the state at the next one (module docstring); ``work``
    holds 4 n floats."""
    n = inp.q.size
    dt, dt2 = P.dt, P.dt2
    qm, w = inp.q, inp.w
    for i in range(n):
        qt = qm[i] - st[i]  # (26)
        qh[i] = st[i]
        qhd[i] = st[n + i] + P.Ko1[i] * qt + P.Kc[i] * qm[i]  # (24)
        if P.mode == IMPLICIT:
            sg = P.pred[i] * qt / (dt2 * P.Ko3[i])
            sg = min(max(sg, -1.0), 1.0)
            acc = P.Ko2p1[i] * qt + P.Ko3[i] * sg
            y_next = st[n + i] + dt * (acc - P.Kc[i] * w[i])  # (25), implicit Sgn
            st[i] = st[i] + dt * qhd[i] + dt2 * acc
            st[n + i] = y_next
        else:
            sgn = 1.0 if qt > 0 else (-1.0 if qt < 0 else 0.0)
            work[i] = (P.Ko1[i] + P.Kc[i]) * qm[i]  # the held forcing f of the linear system
            work[n + i] = P.Ko2p1[i] * qm[i] + P.Ko3[i] * sgn - P.Kc[i] * w[i]
    if P.mode != IMPLICIT:
        m = 2 * n
        for r in range(m):
            acc_r = 0.0
            for c in range(m):
                acc_r += P.Ad[r, c] * st[c]
            for c in range(m):
                acc_r += P.Bd[r, c] * work[c]
            work[m + r] = acc_r
        for r in range(m):
            st[r] = work[m + r]


@kernel
def rhs(P, st, q, w, qhd, yd):
    """Continuous-time (24)-(25) at ``st = [qh; y]``: ``qh'`` into ``qhd``, ``y'`` into ``yd``
    (``Sgn`` as the sign function, 0 at 0)."""
    n = q.size
    for i in range(n):
        qt = q[i] - st[i]  # (26)
        sgn = 1.0 if qt > 0 else (-1.0 if qt < 0 else 0.0)
        qhd[i] = st[n + i] + P.Ko1[i] * qt + P.Kc[i] * q[i]  # (24)
        yd[i] = P.Ko2p1[i] * qt + P.Ko3[i] * sgn - P.Kc[i] * w[i]  # (25)


class ModelFreeObserver(KernelObserver):
    """Paper's dynamic-model-free observer, eqs. (24)-(25) (Cobanoglu et al.)."""

    description = "paper's dynamic-model-free observer, eqs. (24)-(25)"
    Options = ModelFreeOptions
    estimates_position = True
    kernels = ObserverKernels(init_given, step)
    rhs_kernel = rhs
    aux_option = "y0"  # the option holding the auxiliary initial state

    def __init__(
        self,
        options: ModelFreeOptions | None = None,
        context: BuildContext | None = None,
        **kw: Any,
    ) -> None:
        self._setup(context, options, kw)
        n, dt = self.n, self.dt
        gains = context.gains
        self.name = "model-free"
        self.gains = g = gains
        mode = self.options.discretization
        dt2 = self.dt**2
        # continuous linear part d/dt [qh; y] = A [qh; y] + f (f held over the sample)
        A = np.block([[-np.diag(g.Ko1), np.eye(n)], [-np.diag(g.Ko2 + 1.0), np.zeros((n, n))]])
        if mode == "zoh":
            big = np.zeros((4 * n, 4 * n))
            big[: 2 * n, : 2 * n] = A * dt
            big[: 2 * n, 2 * n :] = np.eye(2 * n) * dt
            from scipy.linalg import expm  # only here: scipy costs ~0.3 s of import

            E = expm(big)
            Ad, Bd = E[: 2 * n, : 2 * n], E[: 2 * n, 2 * n :]
        else:
            Ad, Bd = np.eye(2 * n) + A * dt, np.eye(2 * n) * dt
        f = lambda a: np.ascontiguousarray(a, dtype=float)
        Ko2p1 = f(g.Ko2 + 1.0)
        self.params = ModelFreeParams(
            _MODES[mode], self.dt, dt2, f(g.Ko1), Ko2p1, f(g.Ko3), f(g.Kc),
            f(1.0 - dt2 * Ko2p1), f(Ad), f(Bd),
        )  # fmt: skip
        self.state_size, self.work_size = 2 * n, 4 * n

    def at_rest_aux(self, q_meas: Array) -> Array:
        """``y(0) = -Kc q(0)``: with ``qh(0) = q(0)`` the estimate (24) starts at ``qh'(0) = 0``."""
        return -self.params.Kc * np.asarray(q_meas, float)

    def rhs(self, state: Array, q: Array, w: Array) -> tuple[Array, Array]:
        """Continuous-time ``(qh', y')`` of (24)-(25) at ``state = [qh; y]``, with ``w`` the
        controller's ``J^{-1}(xd' + alpha e)``."""
        qh_dot, y_dot = np.empty(self.n), np.empty(self.n)
        f = lambda a: np.ascontiguousarray(a, dtype=float)
        rhs(self.params, f(state), f(q), f(w), qh_dot, y_dot)
        return qh_dot, y_dot

    def describe(self) -> dict[str, Any]:
        """Settings shown in the run's table."""
        return {"discretization (not in the paper)": self.options.discretization}
