"""Levant's robust exact differentiator (first order; the super-twisting differentiator).

Continuous time (Levant, "Robust exact differentiation via sliding mode technique",
Automatica 34(3), 1998; parameters lambda_1 = 1.5, lambda_0 = 1.1 from Levant 2003)::

    z0' = -k1 |z0 - q|^(1/2) sign(z0 - q) + z1,   z1' = -k2 Sgn(z0 - q)
    k1 = lambda_1 L^(1/2),  k2 = lambda_0 L

with ``L`` a bound on |q''| (rad/s^2). The velocity estimate is ``z1``; ``qh = z0``.

Discretisation: implicit (backward) Euler of both set-valued terms, with the prediction error
taken against the current reading ``q_k`` (the implicit super-twisting discretisation of
Brogliato, Polyakov & Efimov, IEEE TAC 65(8), 2020, which removes numerical chattering). With
``w = z0 + dt z1 - q_k`` and ``s = z0+ - q_k`` the step solves
``s + dt k1 |s|^(1/2) sign(s) + dt^2 k2 Sgn(s) = w`` in closed form::

    |w| <= dt^2 k2 :  s = 0,  Sgn = w / (dt^2 k2)
    otherwise       :  sqrt|s| = (-dt k1 + sqrt(dt^2 k1^2 + 4 (|w| - dt^2 k2))) / 2,
                       Sgn = sign(w)
    z0+ = q_k + s,  z1+ = z1 - dt k2 Sgn

It is exact for constant-velocity motion and does not chatter at 1 kHz.
"""

from __future__ import annotations

import math
from collections import namedtuple
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from robotfb.context import BuildContext
from robotfb.kernels import ObserverKernels, kernel
from robotfb.observers.base import KernelObserver, init_at_reading

#: ``dt`` (s), ``k1 = lambda1 L^(1/2)``, ``k2 = lambda0 L``.
LevantParams = namedtuple("LevantParams", "dt k1 k2")


class LevantOptions(BaseModel):
    """Options of the Levant differentiator (defaults tuned for planar2 at 1 kHz)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    L: float = Field(100.0, gt=0, description="Lipschitz bound of q' (bound on |q''|), rad/s^2")
    lambda1: float = Field(1.5, gt=0, description="lambda_1 (Levant 2003)")
    lambda0: float = Field(1.1, gt=0, description="lambda_0 (Levant 2003)")


@kernel
def step(P, st, inp, qh, qhd, work):
    """Implicit super-twisting step; estimates at this sample (they are also the state)."""
    n = inp.q.size
    dt, k1, k2 = P.dt, P.k1, P.k2
    thr = dt * dt * k2
    for i in range(n):
        z0, z1 = st[i], st[n + i]
        wv = z0 + dt * z1 - inp.q[i]
        aw = abs(wv)
        if aw <= thr:
            s = 0.0
            sg = wv / thr
        else:
            root = 0.5 * (-dt * k1 + math.sqrt((dt * k1) ** 2 + 4.0 * max(aw - thr, 0.0)))
            sw = 1.0 if wv > 0 else -1.0
            s = sw * root**2
            sg = sw
        z0n = inp.q[i] + s
        z1n = z1 - dt * k2 * sg
        st[i] = z0n
        st[n + i] = z1n
        qh[i] = z0n
        qhd[i] = z1n


class LevantObserver(KernelObserver):
    """Levant robust exact differentiator (super-twisting), implicit discretisation."""

    description = "Levant robust exact differentiator (super-twisting), implicit Euler"
    Options = LevantOptions
    estimates_position = True
    kernels = ObserverKernels(init_at_reading, step)

    def __init__(
        self, options: LevantOptions | None = None, context: BuildContext | None = None, **kw: Any
    ) -> None:
        o = self._setup(context, options, kw)
        n = self.n
        self.name = "levant"
        self.params = LevantParams(self.dt, o.lambda1 * math.sqrt(o.L), o.lambda0 * o.L)
        self.state_size = 2 * n

    def describe(self) -> dict[str, Any]:
        """Settings for the table."""
        o = self.options
        return {
            "L [rad/s^2]": o.L,
            "lambda1": o.lambda1,
            "lambda0": o.lambda0,
            "discretization": "implicit Euler (Brogliato et al. 2020)",
        }
