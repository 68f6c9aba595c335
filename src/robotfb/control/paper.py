"""The built-in controller ``paper``: the task-space law (37) with Omega1 of (32) as a block.

Its kernels are :func:`robotfb.control.task_space.task_context` and
:func:`robotfb.control.task_space.torque` (the law is written there once) over the record
:data:`PaperParams`, with ``alpha`` and ``Kc`` from ``[gains]`` (the default ``Kc = 10 diag
M(q0)`` of :mod:`robotfb.robots.defaults` for robots other than planar2).

Null space: (37) damps self-motion already (``Kc (w - qh')``, with ``w`` in the row space of
J), so its null-space term is a velocity: ``nu = (I - J^+ J) kv (q_c - q)``, ``kv = kp / kd``,
added to the desired joint velocity w inside the Kc term: ``Kc nu``
(:func:`robotfb.control.base.null_space_velocity`). Its default ``kp = 4`` 1/s^2 (kv = 0.4
1/s, slower than the other controllers' 25: a faster posture pull costs (37) tracking, measured
by benchmarks/null_space_drift.py) (gradient projection, Liegeois, IEEE Trans. SMC
7(12), 1977). It is off by default here: (37) has none, and every result of the paper's
controller stays what it was; ``controller.null_space = true`` adds it on a redundant arm
(Theorem 1 then does not cover the loop).
"""

from __future__ import annotations

from collections import namedtuple
from typing import Any

import numpy as np
from pydantic import Field

from robotfb.control.base import (
    ControllerBase,
    ControllerKernels,
    ControllerOptions,
    null_space_velocity,
    shared_context,
)
from robotfb.control.task_space import torque
from robotfb.kernels import kernel

#: ``alpha`` (1/s), ``Kc`` (n, N m s/rad) and the null-space record ``ns``.
PaperParams = namedtuple("PaperParams", "alpha Kc ns")


class PaperOptions(ControllerOptions):
    """The paper's controller takes its gains from ``[gains]`` (alpha, Kc); only the
    null-space options are its own."""

    ns_kp: float = Field(4.0, ge=0, description="null-space posture rate kp, 1/s^2 (kv = kp/kd)")


@kernel(inline="always")
def paper_torque(fam, P, W, CP, xd1, xd2, q, qh, qhd, C, tau):
    """The torque (37) (plus the null-space term when it is on)."""
    ok = torque(fam, P, W, CP.alpha, CP.Kc, xd1, xd2, q, qh, qhd, C, tau)
    if not null_space_velocity(fam, P, W, CP.ns, CP.Kc, q, C, tau):
        ok = False
    return ok


class PaperController(ControllerBase):
    """The paper's task-space law (37) with Omega1 (32); gains alpha, Kc from [gains]."""

    name = "paper"
    description = "the paper's task-space law (37) with Omega1 (32); alpha, Kc from [gains]"
    Options = PaperOptions
    kernels = ControllerKernels(shared_context, paper_torque)
    null_space_default = False
    null_law = "Kc (I - J^+ J) kv (q_c - q), kv = kp / kd"

    def __init__(self, options: PaperOptions | None = None, context: Any = None) -> None:
        self._setup(options, context)
        g = self.gains
        self.params = PaperParams(
            float(g.alpha), np.ascontiguousarray(g.Kc, dtype=float), self._null()
        )
        self.theorem = not self.params.ns.on

    def describe(self) -> dict[str, Any]:
        """Settings: the law and where its gains come from."""
        return {
            "law": "(37) with Omega1 (32)",
            "gains": "alpha, Kc of [gains]",
            **super().describe(),
        }
