"""The Robot protocol's Python methods evaluated by a robot family's compiled kernels.

A robot that ships a kernel set (:data:`robotfb.kernels.Family`, with its parameter record
``params`` and its scratch ``work()``) gets ``kinematics``, ``jacobian_dot``, ``task_solve``,
``mass``, ``coriolis``, ``gravity`` and ``forward_dynamics`` from this mixin: the analysis code,
the conformance checks and the users' scripts then call the very arithmetic the compiled driver
runs, instead of a second copy of the model written in numpy. One call costs a few
microseconds of numba dispatch; these methods serve analysis, not the control loop.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from robotfb.robots.base import Array


class KernelMethods:
    """Mixin: the Robot protocol's model methods from ``self.kernels`` (a Family).

    The class must provide ``n`` (joints), ``task_labels`` (one per task coordinate),
    ``kernels``, ``params`` and ``work()``.
    """

    kernels: Any
    params: Any
    n: int
    task_labels: tuple[str, ...]

    def work(self) -> Any:  # pragma: no cover - provided by the robot
        raise NotImplementedError

    def _at(self, q: Array) -> tuple[Any, Array]:
        """Scratch prepared at ``q`` (``prepare`` of the family)."""
        q = np.ascontiguousarray(q, dtype=float)
        W = self.work()
        self.kernels.prepare(self.params, W, q)
        return W, q

    def kinematics(self, q: Array) -> tuple[Array, Array]:
        """Task position ``x = f(q)`` (1) and Jacobian ``J(q)`` (3)."""
        W, q = self._at(q)
        m = len(self.task_labels)
        x, e, J = np.empty(m), np.empty(m), np.empty((m, self.n))
        self.kernels.task(self.params, W, np.zeros(m), x, e)
        self.kernels.jacobian(self.params, W, J)
        return x, J

    def jacobian_dot(self, q: Array, v: Array) -> Array:
        """``Jdot(q, v)``, column j from the kernel's ``Jdot(q, v) e_j``."""
        W, q = self._at(q)
        v = np.ascontiguousarray(v, dtype=float)
        m = len(self.task_labels)
        D, out = np.empty((m, self.n)), np.empty(m)
        for j, unit in enumerate(np.eye(self.n)):
            self.kernels.jdot_w(self.params, W, v, unit, out)
            D[:, j] = out
        return D

    def task_solve(self, J: Array, b: Array) -> Array:
        """``J^{-1} b`` by the family's solver (the controller's).

        Raises
        ------
        numpy.linalg.LinAlgError
            When J is exactly singular.
        """
        out = np.empty(self.n)
        J = np.ascontiguousarray(J, dtype=float)
        ok = self.kernels.solve(self.params, self.work(), J, np.ascontiguousarray(b, float), out)
        if not ok:
            raise np.linalg.LinAlgError("Singular matrix")
        return out

    def mass(self, q: Array) -> Array:
        """Inertia matrix ``M(q)`` of (12)."""
        W, _ = self._at(q)
        M = np.empty((self.n, self.n))
        self.kernels.mass(self.params, W, M)
        return M

    def gravity(self, q: Array) -> Array:
        """Gravity torque ``G(q)`` of (12): the kernel's ``Vm(q, 0) 0 + G(q)``."""
        W, _ = self._at(q)
        z, out = np.zeros(self.n), np.empty(self.n)
        self.kernels.bias(self.params, W, z, z, out)
        return out

    def coriolis(self, q: Array, v: Array) -> Array:
        """``Vm(q, v)``, column j from the kernel's ``Vm(q, v) e_j + G(q)`` less ``G(q)``."""
        W, _ = self._at(q)
        v = np.ascontiguousarray(v, dtype=float)
        z, G, out = np.zeros(self.n), np.empty(self.n), np.empty(self.n)
        self.kernels.bias(self.params, W, z, z, G)
        V = np.empty((self.n, self.n))
        for j, unit in enumerate(np.eye(self.n)):
            self.kernels.bias(self.params, W, v, unit, out)
            V[:, j] = out - G
        return V

    def forward_dynamics(self, q: Array, v: Array, tau: Array) -> Array:
        """q'' of (12) at ``(q, v, tau)`` by the family's ``accel`` (NaN where M(q) could not be
        factorised)."""
        W, q = self._at(q)
        self.kernels.base(self.params, W, q)
        qdd = np.empty(self.n)
        ok = self.kernels.accel(
            self.params,
            W,
            q,
            np.zeros(self.n),
            np.ascontiguousarray(v, dtype=float),
            np.ascontiguousarray(tau, dtype=float),
            qdd,
        )
        return qdd if ok else np.full(self.n, np.nan)
