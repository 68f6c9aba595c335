"""The built-in controller ``paper``: the task-space law (37) with Omega1 of (32) as a block.

Its kernels are :func:`robotfb.control.task_space.task_context` and
:func:`robotfb.control.task_space.torque` (the law is written there once) over the record
:data:`PaperParams`, with ``alpha`` and ``Kc`` from ``[gains]`` (the default ``Kc = 10 diag
M(q0)`` of :mod:`robotfb.robots.defaults` for robots other than planar2). The null-space term of
:mod:`robotfb.control.base` is off by default here: (37) has none, and every result of the paper's
controller stays what it was; ``controller.null_space = true`` adds it on a redundant arm (Theorem
1 then does not cover the loop).
"""

from __future__ import annotations

from collections import namedtuple
from typing import Any

import numpy as np

from robotfb.control.base import (
    ControllerBase,
    ControllerKernels,
    ControllerOptions,
    null_space,
    shared_context,
)
from robotfb.control.task_space import torque
from robotfb.kernels import kernel

#: ``alpha`` (1/s), ``Kc`` (n, N m s/rad) and the null-space record ``ns``.
PaperParams = namedtuple("PaperParams", "alpha Kc ns")


class PaperOptions(ControllerOptions):
    """The paper's controller takes its gains from ``[gains]`` (alpha, Kc); only the
    null-space options are its own."""


@kernel(inline="always")
def paper_torque(fam, P, W, CP, xd1, xd2, q, qh, qhd, C, tau):
    """The torque (37) (plus the null-space term when it is on)."""
    ok = torque(fam, P, W, CP.alpha, CP.Kc, xd1, xd2, q, qh, qhd, C, tau)
    if not null_space(fam, P, W, CP.ns, q, qhd, C, tau):
        ok = False
    return ok


class PaperController(ControllerBase):
    """The paper's task-space law (37) with Omega1 (32); gains alpha, Kc from [gains]."""

    name = "paper"
    description = "the paper's task-space law (37) with Omega1 (32); alpha, Kc from [gains]"
    Options = PaperOptions
    kernels = ControllerKernels(shared_context, paper_torque)
    null_space_default = False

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
