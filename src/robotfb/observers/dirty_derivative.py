"""Filtered backward difference ("dirty derivative") of the encoder reading.

The continuous filter is ``v = b s / (s + b) q``. At the sample period ``dt`` its pole is mapped
exactly, ``a = exp(-b dt)``, and the derivative is the backward difference::

    v_k = a v_{k-1} + (1 - a) (q_k - q_{k-1}) / dt

i.e. the exact (zero-order-hold) discretisation of the low-pass ``b / (s + b)`` driven by the
backward difference, which is exact for constant-velocity motion. A standard industrial
velocity estimate (e.g. Astrom & Murray, *Feedback Systems*, 2nd ed., Sec. 11.5; Siciliano et
al., *Robotics*, Sec. 8.5). It does not estimate q: ``qh = q`` (qt = 0 for the controller).
"""

from __future__ import annotations

import math
from collections import namedtuple
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from robotfb.context import BuildContext
from robotfb.kernels import ObserverKernels, kernel
from robotfb.observers.base import KernelObserver, init_at_reading

#: ``dt`` (s) and the discrete pole ``a = exp(-b dt)``.
DirtyParams = namedtuple("DirtyParams", "dt a")


class DirtyDerivativeOptions(BaseModel):
    """Options of the filtered derivative (default tuned for planar2 at 1 kHz)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    bandwidth: float = Field(100.0, gt=0, description="filter bandwidth b, rad/s")


@kernel
def step(P, st, inp, qh, qhd, work):
    """``v_k = a v_{k-1} + (1 - a)(q_k - q_{k-1}) / dt``; the state keeps the reading."""
    n = inp.q.size
    a = P.a
    for i in range(n):
        v_new = a * st[n + i] + (1.0 - a) * (inp.q[i] - st[i]) / P.dt
        st[i] = inp.q[i]
        st[n + i] = v_new
        qh[i] = inp.q[i]
        qhd[i] = v_new


class DirtyDerivativeObserver(KernelObserver):
    """Filtered backward difference v = b s/(s + b) q, pole exp(-b dt) exact."""

    description = "filtered backward difference b s/(s+b), exact pole exp(-b dt)"
    Options = DirtyDerivativeOptions
    estimates_position = False
    kernels = ObserverKernels(init_at_reading, step)

    def __init__(
        self,
        options: DirtyDerivativeOptions | None = None,
        context: BuildContext | None = None,
        **kw: Any,
    ) -> None:
        self._setup(context, options, kw)
        n, dt = self.n, self.dt
        self.name = "dirty-derivative"
        self.params = DirtyParams(self.dt, math.exp(-self.options.bandwidth * dt))
        self.state_size = 2 * n

    def describe(self) -> dict[str, Any]:
        """Settings for the table."""
        return {"bandwidth [rad/s]": self.options.bandwidth, "pole": self.params.a}
