"""Controller plugins that fail in each way a plugin can (tests/test_hostile_plugins.py): their
constructor raises, their kernel raises, has a wrong signature or allocates. Each subclasses
the built-in PD + gravity controller, so the rest is valid."""

from __future__ import annotations

import numpy as np

from robotfb.control.base import ControllerKernels, shared_context
from robotfb.control.pd_gravity import PDGravityController
from robotfb.kernels import kernel


class CtorRaises(PDGravityController):
    """Raises in its constructor."""

    def __init__(self, options=None, context=None):
        raise ZeroDivisionError("the controller divided by zero")


@kernel(cache=False)
def _raising(fam, P, W, CP, xd1, xd2, q, qh, qhd, C, tau):
    raise ValueError("controller kernel refused the state")


@kernel(cache=False)
def _wrong_signature(fam, P):
    pass


@kernel(cache=False)
def _allocating(fam, P, W, CP, xd1, xd2, q, qh, qhd, C, tau):
    tmp = np.zeros(q.size)
    tau[:] = tmp


class KernelRaises(PDGravityController):
    """Its compiled torque raises."""

    kernels = ControllerKernels(shared_context, _raising)


class WrongSignature(PDGravityController):
    """Its compiled torque takes two arguments, not eleven."""

    kernels = ControllerKernels(shared_context, _wrong_signature)


class Allocates(PDGravityController):
    """Its compiled torque allocates (refused by kernels compiled without reference counting)."""

    kernels = ControllerKernels(shared_context, _allocating)
