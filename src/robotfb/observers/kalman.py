"""Kinematic Kalman filter on the encoder reading, per joint, steady-state gain.

The joint is modelled as a chain of integrators driven by white noise, sampled at ``dt``
(Bar-Shalom, Li & Kirubarajan, *Estimation with Applications to Tracking and Navigation*, 2001,
Sec. 6.3 "discrete white noise" models):

* ``model = "ca"`` (default), constant acceleration: state ``[q, q', q'']``,
  ``F = [[1, dt, dt^2/2], [0, 1, dt], [0, 0, 1]]``, ``Q = sigma_j^2 G G^T``,
  ``G = [dt^3/6, dt^2/2, dt]`` (piecewise-constant jerk of standard deviation ``sigma_j``);
* ``model = "cv"``, constant velocity: ``[q, q']``, ``G = [dt^2/2, dt]`` (piecewise-constant
  acceleration ``sigma_a``): the alpha-beta filter.

The measurement is ``q`` with variance ``R = delta^2 / 12 + noise_std^2`` from the encoder
quantum ``delta = 2 pi / counts`` and the noise level of ``[sensing]`` (floored at
``min_measurement_std^2``; ``measurement_std`` overrides). The gain is the steady-state one of the
discrete Riccati equation (scipy ``solve_discrete_are``), the filter runs predict-then-update and
outputs the updated estimate at each sample.
"""

from __future__ import annotations

from collections import namedtuple
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from robotfb.context import BuildContext
from robotfb.kernels import ObserverKernels, kernel
from robotfb.observers.base import Array, KernelObserver, init_at_reading, predict_correct

#: ``F`` (m, m) the transition matrix and ``K`` (m,) the steady-state gain.
KalmanParams = namedtuple("KalmanParams", "F K")


class KalmanOptions(BaseModel):
    """Options of the kinematic Kalman filter (defaults tuned for planar2 at 1 kHz)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    model: Literal["ca", "cv"] = Field("ca", description="ca: constant acceleration; cv: velocity")
    process_std: float = Field(
        200.0, gt=0, description="sigma_j (rad/s^3, ca) or sigma_a (rad/s^2, cv) of the noise"
    )
    measurement_std: float | None = Field(
        None, gt=0, description="measurement noise std, rad; default from [sensing]"
    )
    min_measurement_std: float = Field(
        1e-5, gt=0, description="floor of the measurement std for ideal sensing, rad"
    )


def discrete_model(dt: float, model: str) -> tuple[Array, Array, Array]:
    """``(F, G, H)`` of the discrete white-noise kinematic model."""
    if model == "ca":
        F = np.array([[1.0, dt, dt * dt / 2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
        G = np.array([dt**3 / 6, dt * dt / 2, dt])
    else:
        F = np.array([[1.0, dt], [0.0, 1.0]])
        G = np.array([dt * dt / 2, dt])
    H = np.zeros(len(G))
    H[0] = 1.0
    return F, G, H


def steady_state_gain(dt: float, model: str, process_std: float, meas_std: float) -> Array:
    """Steady-state Kalman gain (updated-estimate form) of the kinematic model."""
    from scipy.linalg import solve_discrete_are  # imported here: scipy is slow to import

    F, G, H = discrete_model(dt, model)
    Q = process_std**2 * np.outer(G, G)
    R = np.array([[meas_std**2]])
    P = solve_discrete_are(F.T, H[:, None], Q, R)  # a priori covariance
    return P @ H / (H @ P @ H + meas_std**2)


@kernel
def step(P, st, inp, qh, qhd, work):
    """Predict with F, update with the reading; the updated estimates of this sample."""
    predict_correct(P.F, P.K, P.K, False, st, inp, qh, qhd, work)


class KalmanObserver(KernelObserver):
    """Kinematic (constant-acceleration) Kalman filter on the encoder signal, per joint."""

    description = "kinematic constant-acceleration Kalman filter, noise from the encoder"
    Options = KalmanOptions
    estimates_position = True
    kernels = ObserverKernels(init_at_reading, step)

    def __init__(
        self, options: KalmanOptions | None = None, context: BuildContext | None = None, **kw: Any
    ) -> None:
        o = self._setup(context, options, kw)
        n, dt = self.n, self.dt
        sensor = context.sensor
        self.name = "kalman"
        if o.measurement_std is not None:
            self.meas_std, src = o.measurement_std, "[observer] measurement_std"
        else:
            var = sensor.measurement_variance() if sensor is not None else 0.0
            self.meas_std = max(float(np.sqrt(var)), o.min_measurement_std)
            src = (
                "[sensing]: sqrt(delta^2/12 + noise_std^2)" if var > 0 else "floor (ideal sensing)"
            )
        self.meas_source = src
        self.F, _, self.H = discrete_model(dt, o.model)
        self.K = steady_state_gain(dt, o.model, o.process_std, self.meas_std)
        self.m = len(self.K)
        self.params = KalmanParams(np.ascontiguousarray(self.F), np.ascontiguousarray(self.K))
        self.state_size, self.work_size = self.m * n, self.m

    def describe(self) -> dict[str, Any]:
        """Settings for the table."""
        o = self.options
        return {
            "model": o.model,
            "process_std": o.process_std,
            "measurement std [rad]": self.meas_std,
            "measurement std from": self.meas_source,
            "steady-state gain": self.K.tolist(),
        }
