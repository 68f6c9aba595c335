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

from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from robotfb.control.gains import Gains
from robotfb.control.task_space import TaskContext
from robotfb.observers.base import Array, ObserverBase


class ModelFreeOptions(BaseModel):
    """Options of the paper's observer (its gains are the run's Ko1, Ko2, Ko3, Kc, alpha)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    discretization: Literal["implicit", "euler", "zoh"] = Field(
        "implicit",
        description="implicit: Euler with implicit Sgn (default); euler: explicit Sgn; "
        "zoh: exact for held inputs (biased)",
    )


class ModelFreeObserver(ObserverBase):
    """Paper's dynamic-model-free observer, eqs. (24)-(25) (Cobanoglu et al.)."""

    description = "paper's dynamic-model-free observer, eqs. (24)-(25)"
    Options = ModelFreeOptions
    estimates_position = True

    def __init__(
        self, n: int, dt: float, gains: Gains, options: ModelFreeOptions | None = None, **kw: Any
    ) -> None:
        self._setup(n, dt, options, kw)
        self.name = "model-free"
        self.gains = gains
        g = gains
        self._Ko1, self._Ko2p1, self._Ko3, self._Kc = g.Ko1, g.Ko2 + 1.0, g.Ko3, g.Kc
        self._mode = self.options.discretization
        self._dt2 = self.dt**2
        self._pred = 1.0 - self._dt2 * self._Ko2p1  # qt coefficient of the predicted error
        # continuous linear part d/dt [qh; y] = A [qh; y] + f (f held over the sample)
        A = np.block([[-np.diag(g.Ko1), np.eye(n)], [-np.diag(g.Ko2 + 1.0), np.zeros((n, n))]])
        if self._mode == "zoh":
            big = np.zeros((4 * n, 4 * n))
            big[: 2 * n, : 2 * n] = A * dt
            big[: 2 * n, 2 * n :] = np.eye(2 * n) * dt
            from scipy.linalg import expm  # only here: scipy costs ~0.3 s of import

            E = expm(big)
            self._Ad, self._Bd = E[: 2 * n, : 2 * n], E[: 2 * n, 2 * n :]
        else:
            self._Ad, self._Bd = np.eye(2 * n) + A * dt, np.eye(2 * n) * dt

    def init(self, q_meas: Array, qh0: Array, aux0: Array) -> Array:
        """State ``[qh; y]`` from ``qh(0)`` (rad) and ``y(0)`` (rad/s)."""
        return np.concatenate([np.asarray(qh0, float), np.asarray(aux0, float)])

    def at_rest_aux(self, q_meas: Array) -> Array:
        """``y(0) = -Kc q(0)``: with ``qh(0) = q(0)`` the estimate (24) starts at ``qh'(0) = 0``."""
        return -self._Kc * np.asarray(q_meas, float)

    def rhs(self, state: Array, q: Array, ctx: TaskContext) -> tuple[Array, Array]:
        """Continuous-time ``(qh', y')`` of (24)-(25) at ``state = [qh; y]``."""
        n = self.n
        qh, y = state[:n], state[n:]
        qt = q - qh  # (26)
        qh_dot = y + self._Ko1 * qt + self._Kc * q  # (24)
        y_dot = self._Ko2p1 * qt + self._Ko3 * np.sign(qt) - self._Kc * ctx.w  # (25)
        return qh_dot, y_dot

    def step(self, state: Array, q_meas: Array, ctx: TaskContext) -> tuple[Array, Array, Array]:
        """Estimates at this sample and the state at the next one (see module docstring)."""
        n = self.n
        qh, y = state[:n], state[n:]
        qt = q_meas - qh  # (26)
        qh_dot = y + self._Ko1 * qt + self._Kc * q_meas  # (24)
        if self._mode == "implicit":
            sigma = np.clip(self._pred * qt / (self._dt2 * self._Ko3), -1.0, 1.0)
            acc = self._Ko2p1 * qt + self._Ko3 * sigma
            y_next = y + self.dt * (acc - self._Kc * ctx.w)  # (25), implicit Sgn
            qh_next = qh + self.dt * qh_dot + self._dt2 * acc
            return np.concatenate([qh_next, y_next]), qh, qh_dot
        # held forcing of the linear system: qh' = -Ko1 qh + y + (Ko1 + Kc) q,
        # y' = -(Ko2 + 1) qh + (Ko2 + 1) q + Ko3 Sgn(qt) - Kc w
        f = np.concatenate(
            [
                (self._Ko1 + self._Kc) * q_meas,
                self._Ko2p1 * q_meas + self._Ko3 * np.sign(qt) - self._Kc * ctx.w,
            ]
        )
        new_state = self._Ad @ state + self._Bd @ f
        return new_state, qh, qh_dot

    def describe(self) -> dict[str, Any]:
        """Settings shown in the run's table."""
        return {"discretization (not in the paper)": self.options.discretization}
