"""Conformance checks any controller plugin should pass (robotfb's tests run them on every
registered controller; plugin authors call :func:`check_controller` in their own tests).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from robotfb.control.base import python_kernels

Array = np.ndarray


def states(ctrl: Any, count: int = 5, seed: int = 0) -> list[tuple[Array, ...]]:
    """``count`` fixed states ``(q, qh, qh', xd, xd', xd'')`` near the controller's q0 (the
    desired pose a small offset from the task pose at q)."""
    rng = np.random.default_rng(seed)
    n = ctrl.n
    out = []
    for _ in range(count):
        q = ctrl.q0 + rng.normal(0, 0.05, n)
        x, _ = ctrl.model.kinematics(q)
        xd = np.asarray(x, float).copy()
        xd[: min(3, xd.size)] += rng.normal(0, 0.01, min(3, xd.size))
        m = xd.size
        out.append((q, q + rng.normal(0, 0.01, n), rng.normal(0, 0.3, n), xd,
                    rng.normal(0, 0.1, m), rng.normal(0, 0.5, m)))  # fmt: skip
    return out


def _python_step(ctrl: Any, s: tuple[Array, ...]) -> Array:
    fam, P, W, _ = ctrl.blocks()
    ks = python_kernels(ctrl.kernels)
    q, qh, qhd, xd, xd1, xd2 = (np.ascontiguousarray(a, dtype=float) for a in s)
    C = ctrl.work()
    tau = np.empty(ctrl.n)
    assert ks.context(fam, P, W, ctrl.params, q, xd, xd1, np.inf, C, np.zeros(2))
    assert ks.torque(fam, P, W, ctrl.params, xd1, xd2, q, qh, qhd, C, tau)
    return tau


def check_controller(ctrl: Any, reference: Any = None, rtol: float = 1e-9) -> dict[str, Any]:
    """Check the controller contract at fixed states.

    Checks: kernels and a parameter record starting with ``alpha`` and ending with ``ns``;
    the torque's shape and finiteness; determinism (bit for bit); the compiled step equal to
    the interpreted kernels (``python_kernels``, to ``rtol``); and, when ``reference`` (a
    function ``(ctrl, q, qh, qh', xd, xd', xd'') -> tau`` evaluated independently, e.g.
    :data:`robotfb.control.reference.REFERENCES`) is given, the torque equal to it (to
    ``1e-8`` relative to the torque's size).

    Returns
    -------
    dict
        ``states`` checked and whether the ``reference`` was compared.

    Raises
    ------
    AssertionError
        Naming the first broken rule.
    """
    name = ctrl.name
    assert ctrl.kernels is not None and len(ctrl.kernels) == 2, f"{name}: kernels"
    assert ctrl.params._fields[0] == "alpha", f"{name}: the record starts with alpha"
    assert ctrl.params._fields[-1] == "ns", f"{name}: the record ends with ns"
    assert isinstance(ctrl.describe(), dict), f"{name}: describe() is a dict"
    ss = states(ctrl)
    for s in ss:
        tau = ctrl.step(*s)
        assert tau.shape == (ctrl.n,), f"{name}: torque shape {tau.shape}"
        assert np.all(np.isfinite(tau)), f"{name}: non-finite torque {tau}"
        assert np.array_equal(tau, ctrl.step(*s)), f"{name}: not deterministic"
        py = _python_step(ctrl, s)
        assert np.allclose(py, tau, rtol=rtol, atol=rtol * (1 + np.abs(tau).max())), (
            f"{name}: compiled step {tau} != interpreted kernels {py}"
        )
        if reference is not None:
            ref = reference(ctrl, *s)
            scale = 1.0 + np.abs(ref).max()
            assert np.allclose(tau, ref, rtol=1e-8, atol=1e-8 * scale), (
                f"{name}: torque {tau} != its equation evaluated independently {ref}"
            )
    return {"states": len(ss), "reference": reference is not None}
