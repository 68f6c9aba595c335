"""The built-in controller ``paper``: the task-space law (37) with Omega1 of (32) as a block.

Its kernels are :func:`robotfb.control.task_space.task_context` and
:func:`robotfb.control.task_space.torque` (the law is written there once) over the record
:data:`PaperParams`, with ``alpha`` and ``Kc`` from ``[gains]`` (the default ``Kc = 10 diag
M(q0)`` of :mod:`robotfb.robots.defaults` for robots other than planar2).

Null space (a redundant arm only; J square: off): (37) damps self-motion already (``Kc (w -
qh')``), so its null-space term is the velocity form of :mod:`robotfb.control.base`: a
self-motion velocity ``nu = N kv (q_c - q)``, ``kv = kp / kd``, ``N = I - J^T (J J^T)^{-1} J``,
added to the desired joint velocity ``w`` of (28) in the task context
(:func:`robotfb.control.base.velocity_context`), so that the law and the observer's input see
the same w; with it, the term ``-alpha M J^+ J qh'`` that differentiating ``w = J^+ (xd' +
alpha e)`` gives (for square J the ``-alpha M qh'`` of (32)) replaces ``-alpha M qh'``, which
would damp the self-motion ``nu`` asks for, and the null-space part of the desired joint
acceleration ``M N w'``, which (32) does not feed forward, is added
(:func:`robotfb.control.base.null_feedforward`). On by default, ``kp = 4`` 1/s^2 (kv = 0.4
1/s; drift and tracking measured by benchmarks/null_space_drift.py);
``controller.null_space = false`` gives (37) as written, whose self-motion drifts. Theorem 1
covers square J only (check-gains answers NOT APPLICABLE otherwise).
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
    desired_ahead,
    null_feedforward,
    project,
    velocity_context,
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
    """The torque (37) (with the null-space term, w holds w + nu: :func:`velocity_context`)."""
    ok = torque(fam, P, W, CP.alpha, CP.Kc, xd1, xd2, q, qh, qhd, C, tau)
    n = q.size
    m = C.e.size
    if CP.ns.on and n > m:  # w at t + h: xd' + alpha e to first order in h
        for r in range(m):
            C.rhs[r] = desired_ahead(r, C.J, qhd, xd1, xd2, C.e, CP.alpha)
        if not null_feedforward(fam, P, W, CP.ns, q, qhd, C, C.w, tau):
            return False
    if CP.ns.on and n > C.e.size:  # -alpha M J^+ J qh' = -alpha M qh' + alpha M N qh'
        for i in range(n):
            C.z[i] = qhd[i]
        project(C.J, C.z, C.A, C.jz, C.s)  # C.A: the factor of J J^T, null_velocity's
        for i in range(n):
            t = 0.0
            for c in range(n):
                t += C.M[i, c] * C.z[c]
            tau[i] += CP.alpha * t
    return ok


class PaperController(ControllerBase):
    """The paper's task-space law (37) with Omega1 (32); gains alpha, Kc from [gains]."""

    name = "paper"
    description = "the paper's task-space law (37) with Omega1 (32); alpha, Kc from [gains]"
    Options = PaperOptions
    kernels = ControllerKernels(velocity_context, paper_torque)
    null_law = (
        "w + N kv (q_c - q) in (28), N = I - J^T (J J^T)^{-1} J, kv = kp / kd; "
        "-alpha M J^+ J qh' in (32), + M N w'"
    )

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
