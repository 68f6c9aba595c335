"""The discrete extended state observer (ESO), per joint, current-estimator form.

Each joint is modelled as ``q'' = f + b0 tau`` with the unknown "total disturbance" f (the
coupling, gravity, friction, model error: everything but ``b0 tau``) taken as an extra state
(Han, "From PID to active disturbance rejection control", IEEE TIE 56(3), 2009; linear ESO with
bandwidth parametrisation, Gao, ACC 2003). With ``z = [q, q', f]`` the continuous model is the
chain of integrators ``z1' = z2, z2' = z3 + b0 tau, z3' = 0``. Sampled at ``dt`` with tau held
(exactly: ``Phi = [[1, dt, dt^2/2], [0, 1, dt], [0, 0, 1]]``, ``Gamma = b0 [dt^2/2, dt, 0]``),
the observer predicts and corrects with the current reading (the "current discrete ESO" of
Miklosovic, Radke & Gao, "Discrete implementation and generalization of the extended state
observer", ACC 2006)::

    zbar_k = Phi z_{k-1} + Gamma tau_{k-1}
    z_k    = zbar_k + L (q_k - zbar_k[0])

with L placing the three poles of ``(I - L C) Phi`` at ``beta = exp(-omega0 dt)`` (the exact
image of the continuous ESO's triple pole at ``-omega0``); L is computed by Ackermann's formula.
The velocity estimate is ``z2``, ``qh = z1``. ``b0 = 0`` (default) makes it model-free (f then
includes the whole acceleration); ``b0 > 0`` uses the torque applied over the previous sample.
It is exact for motion with constant acceleration (the integrator chain is exact there).
"""

from __future__ import annotations

import math
from collections import namedtuple
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from robotfb.context import BuildContext
from robotfb.kernels import ObserverKernels, kernel
from robotfb.observers.base import KernelObserver, init_at_reading, predict_correct

#: ``Phi`` (3, 3), ``G`` = Gamma (3,) per unit torque, ``L`` (3,) the correction gain
ESOParams = namedtuple("ESOParams", "Phi G L")


class ESOOptions(BaseModel):
    """Options of the extended state observer (defaults converge in the paper scenario)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    omega0: float = Field(150.0, gt=0, description="observer bandwidth omega0, rad/s")
    b0: float = Field(0.0, ge=0, description="input gain b0 of q'' = f + b0 tau, 1/(kg m^2)")


def discrete_gain(dt: float, omega0: float) -> tuple[np.ndarray, np.ndarray, float]:
    """``(Phi, L, beta)``: the current-estimator gain placing the poles of ``(I - L C) Phi`` at
    ``beta = exp(-omega0 dt)`` (Ackermann: ``L = p(Phi) O^{-1} e3`` with ``O = [C Phi; C Phi^2;
    C Phi^3]``, ``p(z) = (z - beta)^3``)."""
    Phi = np.array([[1.0, dt, dt * dt / 2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    C = np.array([1.0, 0.0, 0.0])
    beta = math.exp(-omega0 * dt)
    I3 = np.eye(3)
    pPhi = (Phi - beta * I3) @ (Phi - beta * I3) @ (Phi - beta * I3)
    O = np.vstack([C @ np.linalg.matrix_power(Phi, k) for k in (1, 2, 3)])
    L = pPhi @ np.linalg.solve(O, np.array([0.0, 0.0, 1.0]))
    return Phi, L, beta


@kernel
def step(P, st, inp, qh, qhd, work):
    """Predict with the held torque, correct with the reading; estimates of this sample."""
    predict_correct(P.Phi, P.G, P.L, True, st, inp, qh, qhd, work)


class ExtendedStateObserver(KernelObserver):
    """Discrete extended state observer per joint (Miklosovic, Radke & Gao 2006)."""

    description = "discrete extended state observer (Han 2009; Miklosovic et al. 2006)"
    Options = ESOOptions
    estimates_position = True
    kernels = ObserverKernels(init_at_reading, step)

    def __init__(
        self, options: ESOOptions | None = None, context: BuildContext | None = None, **kw: Any
    ) -> None:
        o = self._setup(context, options, kw)
        n, dt = self.n, self.dt
        self.name = "eso"
        Phi, L, self.beta = discrete_gain(self.dt, o.omega0)
        G = o.b0 * np.array([dt * dt / 2, dt, 0.0])
        self.params = ESOParams(np.ascontiguousarray(Phi), G, np.ascontiguousarray(L))
        self.state_size, self.work_size = 3 * n, 3

    def describe(self) -> dict[str, Any]:
        """Settings for the table."""
        o = self.options
        return {
            "omega0 [rad/s]": o.omega0,
            "b0 [1/(kg m^2)]": o.b0,
            "discrete poles": self.beta,
            "gain L": self.params.L.tolist(),
            "discretization": "exact ZOH, current estimator (Miklosovic et al. 2006)",
        }
