"""The controller block: its kernel set, its parameter record, the null-space term, and the
Python class users see.

A controller is an immutable description built as ``cls(options, context)`` (a
:class:`~robotfb.context.BuildContext` with the controller's ``model``, the run's ``gains`` and
the initial configuration ``q0``). Like an observer it owns its arithmetic as two kernels over
a parameter record ``CP`` (:data:`ControllerKernels`), which the compiled driver
(:mod:`robotfb.sim.driver`) calls at every sample and the Python methods :meth:`~ControllerBase.
step` call too:

- ``context(fam, P, W, CP, q, xd, xd1, max_cond, C, info)``: the task quantities at the reading
  ``q`` into the scratch ``C`` (:data:`robotfb.control.task_space.ControlWork`): x, e (23), J and
  ``w = J^{-1}(xd' + alpha e)`` (28), the input the paper's observer (25) reads; False when J is
  near singular;
- ``torque(fam, P, W, CP, xd1, xd2, q, qh, qhd, C, tau)``: the torque into ``tau`` from the
  context, the reading ``q`` and the observer's estimates ``qh``, ``qh'``; False when J is
  exactly singular.

``fam, P, W`` are the controller model's robot family kernels, record and scratch
(:data:`robotfb.kernels.Family`). Every controller's record starts with ``alpha`` (the
``w`` it provides to the observer uses it) and ends with ``ns``, its :data:`NullParams`.

The null-space term, for a redundant arm (n joints > m task coordinates) only, has two forms,
with a posture ``q_c`` (default ``q0``) and rates ``kp`` (1/s^2), ``kd`` (1/s):

- acceleration form, for laws that do not damp self-motion (:func:`null_space`): joint
  centring plus joint damping ``tau_0 = M(q) (kp (q_c - q) - kd qh')`` (Nakanishi et al.,
  IJRR 27(6), 2008, Sec. 4) projected into the dynamically consistent null space of J
  (Khatib, IEEE J. Robot. Autom. 3(1), 1987; Siciliano et al., *Robotics*, Springer 2009,
  eq. (8.118))::

      tau_ns = N^T tau_0,   N^T = I - J^T Lambda J M^{-1},   Lambda = (J M^{-1} J^T)^{-1}

  so that ``J M^{-1} tau_ns = 0``: no task acceleration at all with the model's M (the
  projector ``I - J^+ J`` of the damped pseudo-inverse leaks ``lambda^2 (J J^T + lambda^2
  I)^{-1} J`` into the task, and an unweighted projection leaks through M^{-1});
- velocity form, for laws with joint damping ``D (w - qh')`` (the paper's (37), Slotine-Li)
  (:func:`velocity_context`): not a torque but a self-motion velocity ``nu = N kv (q_c -
  q)``, ``kv = kp / kd``, with the exact kinematic projector ``N = I - J^T (J J^T)^{-1} J``
  (``J nu = 0``), added to the desired joint velocity: ``w = J^+ (xd' + alpha e) + nu``
  (gradient projection, Liegeois, IEEE Trans. SMC 7(12), 1977), in the task context, so that
  the law (its damping, its Vm w and Jdot w terms) and the observer's input (``w`` of (25))
  see the same w. ``w + nu`` has the task velocity of ``w``. The laws feed forward only the
  row-space part of w', so the null-space part ``M N w'`` is added
  (:func:`null_feedforward`). A torque ``N^T tau_0`` instead would set up a self-motion that
  the damping ``-D q'`` turns into a task force, and ``D nu`` added to the torque alone
  leaves the observer's w without nu (both track much worse: docs/controllers.md).

For square J it is off.
"""

from __future__ import annotations

import types
from collections import namedtuple
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, create_model

from robotfb.control.task_space import ControlWork, control_work, task_context
from robotfb.kernels import kernel
from robotfb.robots.linalg import cholesky, cholesky_subst
from robotfb.validators import NonNegativeGains, PositiveGains

Array = np.ndarray

#: The kernel set of a controller (see the module docstring).
ControllerKernels = namedtuple("ControllerKernels", "context torque")

#: The null-space term's record: ``on`` (bool), rates ``kp`` (1/s^2) and ``kd`` (1/s) and the
#: posture ``qc`` (n, rad).
NullParams = namedtuple("NullParams", "on kp kd qc")

#: default null-space rates: ``kd`` the rate of the default Kc = 10 diag M(q0) (10 1/s), ``kp``
#: its critically damped companion (kd / 2)^2 (1/s^2)
NS_KD = 10.0
NS_KP = 25.0


class ControllerOptions(BaseModel):
    """Options every built-in controller has: the null-space term (see
    :mod:`robotfb.control.base`)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    null_space: bool | None = Field(
        None,
        description="the null-space term for a redundant arm (default: on)",
    )
    ns_kp: float = Field(NS_KP, ge=0, description="null-space posture rate kp, 1/s^2")
    ns_kd: float = Field(NS_KD, ge=0, description="null-space joint damping rate kd, 1/s")
    posture: tuple[float, ...] | None = Field(
        None, description="null-space posture q_c, rad, per joint (default q0)"
    )


# -- task PD gains: one declaration of omega, zeta, Kp, Kd (computed-torque, pd-gravity) --------
def task_pd_options(
    name: str, doc: str, omega: float, omega_help: str, zeta_help: str, kp_help: str, kd_help: str
) -> type[ControllerOptions]:
    """The options class ``name`` of a controller with task PD gains: ``omega`` (rad/s, default
    ``omega``) and ``zeta`` (default 1), and ``Kp``, ``Kd`` per task coordinate (default: from
    omega and zeta, :func:`task_pd_gains`), with the controller's own descriptions (units)."""
    return create_model(
        name,
        __base__=ControllerOptions,
        __doc__=doc,
        omega=(float, Field(omega, gt=0, description=omega_help)),
        zeta=(float, Field(1.0, gt=0, description=zeta_help)),
        Kp=(PositiveGains | None, Field(None, description=kp_help)),
        Kd=(NonNegativeGains | None, Field(None, description=kd_help)),
    )


def task_pd_gains(o: Any, m: int, scale: Array | None = None) -> tuple[Array, Array]:
    """``(Kp, Kd)`` (m,) of the options ``o`` of :func:`task_pd_options`: the given ones, else
    ``Kp = omega^2 s`` and ``Kd = 2 zeta omega s`` with the per-row scale ``s`` (default 1)."""
    s = np.ones(m) if scale is None else scale
    kp = o.omega**2 * s if o.Kp is None else per_row(o.Kp, m, "Kp")
    kd = 2.0 * o.zeta * o.omega * s if o.Kd is None else per_row(o.Kd, m, "Kd")
    return kp, kd


def rounded(values: Any) -> list[float]:
    """Values to 4 significant digits, for the settings."""
    return [float(f"{v:.4g}") for v in values]


def task_pd_settings(ctrl: Any, kp_unit: str, kd_unit: str, scale: str = "") -> dict[str, Any]:
    """The settings rows of task PD gains ``ctrl.Kp``, ``ctrl.Kd`` and how they were set
    (``scale``: the default's per-row scale as text)."""
    o = ctrl.options
    given = o.Kp is not None and o.Kd is not None
    rule = f"omega^2, 2 zeta omega{scale}, omega = {o.omega:g} rad/s, zeta = {o.zeta:g}"
    return {
        f"Kp [{kp_unit}]": rounded(ctrl.Kp),
        f"Kd [{kd_unit}]": rounded(ctrl.Kd),
        "gains source": "given" if given else rule,
    }


@kernel(inline="always")
def shared_context(fam, P, W, CP, q, xd, xd1, max_cond, C, info):
    """:func:`robotfb.control.task_space.task_context` with the record's ``alpha``: the task
    context every built-in controller uses."""
    return task_context(fam, P, W, q, xd, xd1, CP.alpha, max_cond, C, info)


@kernel(inline="always")
def consistent(C, tau):
    """Adds ``N^T tau_0 = tau_0 - J^T Lambda J M^{-1} tau_0`` to ``tau``, ``tau_0`` in ``C.z``
    (see the module docstring; ``C.M`` holds M(q), ``C.J`` J(q); ``C.L, C.Yt, C.A, C.y, C.s``
    scratch); False (tau unchanged) when M or ``J M^{-1} J^T`` is not positive definite."""
    n = C.z.size
    m = C.e.size
    for i in range(n):
        for c in range(n):
            C.L[i, c] = C.M[i, c]
    if not cholesky(C.L, n):
        return False
    for r in range(m):
        cholesky_subst(C.L, n, C.J[r], C.Yt[r])  # row r of (M^{-1} J^T)^T
    for r in range(m):
        for c in range(m):
            s = 0.0
            for i in range(n):
                s += C.J[r, i] * C.Yt[c, i]
            C.A[r, c] = s  # J M^{-1} J^T
    if not cholesky(C.A, m):
        return False
    cholesky_subst(C.L, n, C.z, C.y)  # M^{-1} tau_0
    for r in range(m):
        s = 0.0
        for i in range(n):
            s += C.J[r, i] * C.y[i]
        C.jz[r] = s
    cholesky_subst(C.A, m, C.jz, C.s)  # Lambda J M^{-1} tau_0
    for i in range(n):
        s = C.z[i]
        for r in range(m):
            s -= C.J[r, i] * C.s[r]
        tau[i] += s
    return True


@kernel(inline="always")
def null_space(fam, P, W, NS, q, qhd, C, tau):
    """Adds ``N^T M(q) (kp (q_c - q) - kd qh')`` to ``tau`` when ``NS.on`` and J has fewer rows
    than columns (``C.M`` holds M(q), ``C.J`` J(q)); False when a factorisation failed."""
    n = q.size
    m = C.e.size
    if not NS.on or n <= m:
        return True
    for i in range(n):
        C.pz[i] = NS.kp * (NS.qc[i] - q[i]) - NS.kd * qhd[i]
    for i in range(n):
        s = 0.0
        for c in range(n):
            s += C.M[i, c] * C.pz[c]
        C.z[i] = s
    return consistent(C, tau)


@kernel(inline="always")
def kinematic(J, z, A, jz, s):
    """``z := (I - J^T (J J^T)^{-1} J) z``, the projection onto the null space of ``J`` (m, n)
    (exact: no damping, so ``J z = 0`` to rounding; ``A`` (m, m), ``jz``, ``s`` (m) scratch);
    False (z unchanged) when ``J J^T`` is not positive definite."""
    n = z.size
    m = jz.size
    for r in range(m):
        for c in range(m):
            t = 0.0
            for i in range(n):
                t += J[r, i] * J[c, i]
            A[r, c] = t
    if not cholesky(A, m):
        return False
    project(J, z, A, jz, s)
    return True


@kernel(inline="always")
def project(J, z, A, jz, s):
    """The projection of :func:`kinematic` with ``A`` holding its Cholesky factor of ``J J^T``
    (a :func:`kinematic` call with this J before it): the factor is computed once a sample."""
    n = z.size
    m = jz.size
    for r in range(m):
        t = 0.0
        for i in range(n):
            t += J[r, i] * z[i]
        jz[r] = t
    cholesky_subst(A, m, jz, s)
    for i in range(n):
        t = 0.0
        for r in range(m):
            t += J[r, i] * s[r]
        z[i] -= t


@kernel(inline="always")
def null_velocity(NS, q, C):
    """``C.nu = N kv (q_c - q)``, ``kv = kp / kd``, ``N = I - J^T (J J^T)^{-1} J`` (``C.J``
    holds J(q)), added to the desired joint velocity ``C.w``, when ``NS.on`` and J has fewer
    rows than columns (else nothing is written); False when ``J J^T`` is singular. ``C.A``
    keeps the factor of ``J J^T`` for :func:`project` (the paper's law projects twice more)."""
    n = q.size
    m = C.e.size
    if not NS.on or n <= m:
        return True
    kv = NS.kp / NS.kd if NS.kd > 0.0 else 0.0
    for i in range(n):
        C.nu[i] = kv * (NS.qc[i] - q[i])
    if not kinematic(C.J, C.nu, C.A, C.jz, C.s):
        return False
    for i in range(n):
        C.w[i] += C.nu[i]
    return True


#: the time step ``h`` (s) of the forward difference of the desired joint velocity along the
#: motion (:func:`null_feedforward`)
FF_H = 1e-3


@kernel(inline="always")
def desired_ahead(r, J, qhd, xd1, xd2, e, gain):
    """Row ``r`` of ``b = xd' + gain e`` (the task velocity command of (28); ``gain``: the
    law's alpha or lambda_r, 1/s) at ``t + h``, ``h = FF_H``, to first order in h along the
    motion: ``xd' + h xd'' + gain (e + h (xd' - J qh'))``, for :func:`null_feedforward`."""
    jv = 0.0
    for c in range(qhd.size):
        jv += J[r, c] * qhd[c]
    return xd1[r] + FF_H * xd2[r] + gain * (e[r] + FF_H * (xd1[r] - jv))


@kernel(inline="always")
def null_feedforward(fam, P, W, NS, q, qhd, C, w, tau):
    """Adds ``M N w'`` to ``tau``: the null-space part of the desired joint acceleration, which
    the velocity form's laws do not feed forward (their ``J^+ (...)`` term is in the row space
    of J). ``w`` is the desired joint velocity ``J^+ b + nu`` at (t, q); ``w' = (w(t + h, q + h
    qh') - w(t, q)) / h``, ``h = FF_H``, with ``b`` at t + h given in ``C.rhs`` (overwritten)
    by the caller; ``C.M`` holds M(q), ``C.J`` J(q) and ``C.A`` the factor of ``J J^T`` that
    :func:`null_velocity` left there (``C.L`` is the factor's scratch at q + h qh'); W is
    prepared at q again on return. False when a solve failed."""
    n = q.size
    h = FF_H
    for i in range(n):
        C.y[i] = q[i] + h * qhd[i]
    fam.prepare(P, W, C.y)
    fam.jacobian(P, W, C.Yt)
    ok = fam.solve(P, W, C.Yt, C.rhs, C.pz)
    kv = NS.kp / NS.kd if NS.kd > 0.0 else 0.0
    for i in range(n):
        C.cw[i] = kv * (NS.qc[i] - C.y[i])
    if not kinematic(C.Yt, C.cw, C.L, C.jz, C.s):
        ok = False
    fam.prepare(P, W, q)
    for i in range(n):
        C.z[i] = (C.pz[i] + C.cw[i] - w[i]) / h
    project(C.J, C.z, C.A, C.jz, C.s)
    for i in range(n):
        t = 0.0
        for c in range(n):
            t += C.M[i, c] * C.z[c]
        tau[i] += t
    return ok


@kernel(inline="always")
def velocity_context(fam, P, W, CP, q, xd, xd1, max_cond, C, info):
    """:func:`shared_context` with the velocity form's self-motion velocity ``nu`` added to
    ``w`` (:func:`null_velocity`): the task context of the laws with joint damping."""
    if not task_context(fam, P, W, q, xd, xd1, CP.alpha, max_cond, C, info):
        return False
    return null_velocity(CP.ns, q, C)


def python_kernel(fn: Any, _memo: dict[Any, Any] | None = None) -> Any:
    """The Python function of kernel ``fn`` with every kernel it calls (through its module's
    globals) replaced by its Python function too, so that it runs on robot families without
    compiled kernels (the generic Python loop)."""
    memo = {} if _memo is None else _memo
    if fn in memo:
        return memo[fn]
    py = getattr(fn, "py_func", None)
    if py is None:
        return fn
    g = dict(py.__globals__)
    out = types.FunctionType(py.__code__, g, py.__name__, py.__defaults__, py.__closure__)
    memo[fn] = out
    for k, v in list(g.items()):
        if hasattr(v, "py_func") and not isinstance(v, type):
            g[k] = python_kernel(v, memo)
    return out


def python_kernels(kernels: ControllerKernels) -> ControllerKernels:
    """:func:`python_kernel` of each kernel of a controller."""
    return ControllerKernels(*(python_kernel(k) for k in kernels))


def task_inertia(model: Any, q: Array) -> Array:
    """``Lambda(q) = (J M^{-1} J^T)^{-1}`` (m, m), the task-space inertia (Khatib 1987) of the
    model at ``q``: kg for position rows, kg m^2 for orientation rows."""
    _, J = model.kinematics(q)
    M = model.mass(q)
    return np.linalg.inv(J @ np.linalg.solve(M, J.T))


def per_row(value: Any, m: int, name: str) -> Array:
    """A scalar or per-task-coordinate vector as an (m,) array (ValueError naming ``name``)."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return np.full(m, float(arr))
    if arr.shape != (m,):
        raise ValueError(f"{name} has {arr.size} values but the task has {m} coordinates")
    return arr.copy()


class ControllerBase:
    """Shared plumbing of the controllers: options, the model, the null-space record, the
    Python ``step`` calling the kernels.

    Subclasses set ``name``, ``description``, ``Options``, ``kernels`` and build ``params``
    (a record starting with ``alpha``, ending with ``ns``) in ``__init__`` after
    :meth:`_setup`.
    """

    name: str = "controller"
    description: str = ""
    Options: Any = None
    options: Any = None
    kernels: Any = None
    params: Any = None
    #: what the controller provides to the observer (``w`` of (28) in ObserverInput)
    provides: frozenset[str] = frozenset({"w"})
    #: what it needs from the observer: the velocity estimate qh' (every built-in), qh
    needs: frozenset[str] = frozenset({"qh", "qh_dot"})
    #: whether Theorem 1 covers the loop with this controller (check-gains)
    theorem: bool = False
    #: the null-space term's default (on for every built-in task-space controller)
    null_space_default: bool = True
    #: the null-space term's law, for the settings
    null_law: str = "N^T M (kp (q_c - q) - kd qh'), N^T = I - J^T Lambda J M^{-1}"

    def _setup(self, options: Any, context: Any) -> Any:
        if context is None or context.model is None or context.gains is None:
            raise TypeError(f"{type(self).__name__} needs a BuildContext (model, gains, q0)")
        self.options = options if options is not None else self.Options()
        model = context.model
        self.model, self.gains = model, context.gains
        self.n = int(model.n)
        self.m = int(model.m or model.n)
        q0 = context.q0 if context.q0 is not None else model.default_q0()
        self.q0 = np.asarray(q0, dtype=float)
        # e = xd - x and J^{-1} b as the model defines them (orientation error, pseudo-inverse)
        self.task_error = model.task_error
        self.task_solve = model.task_solve
        return self.options

    @property
    def M0(self) -> Array:
        """``M(q0)`` of the model (n, n), for default gains: computed when asked (the paper's
        controller never asks, so building it compiles no kernel)."""
        if getattr(self, "_M0", None) is None:
            self._M0 = np.asarray(self.model.mass(self.q0), dtype=float)
        return self._M0

    def _null(self) -> NullParams:
        """The null-space record from the options ``null_space``, ``ns_kp``, ``ns_kd``,
        ``posture``."""
        o = self.options
        on = self.null_space_default if o.null_space is None else bool(o.null_space)
        qc = self.q0 if o.posture is None else per_row(o.posture, self.n, "posture")
        return NullParams(on and self.n > self.m, float(o.ns_kp), float(o.ns_kd), qc.copy())

    def describe_null(self) -> str:
        """The null-space term as shown in the settings."""
        ns = self.params.ns
        if self.n <= self.m:
            return "off (J is square)"
        if not ns.on:
            return (
                f"off: the arm is redundant ({self.n} joints, {self.m} task coordinates) and "
                "its self-motion is not controlled (controller.null_space = true turns it on)"
            )
        qc = "q0" if self.options.posture is None else "given"
        return f"on: {self.null_law}, kp = {ns.kp:g} 1/s^2, kd = {ns.kd:g} 1/s, q_c = {qc}"

    def work(self) -> ControlWork:
        """The kernels' scratch for this controller's model."""
        return control_work(self.n, self.m)

    def blocks(self) -> tuple[Any, Any, Any, bool]:
        """``(family, P, W, compiled)`` of the model (:func:`robotfb.robots.adapter.family_of`)."""
        if getattr(self, "_blocks", None) is None:
            from robotfb.robots.adapter import family_of

            self._blocks = family_of(self.model)
        return self._blocks

    def step(self, q: Array, qh: Array, qh_dot: Array, xd: Array, xd1: Array, xd2: Array) -> Array:
        """The torque, N m, at the reading ``q`` (rad), estimates ``qh`` (rad), ``qh'``
        (rad/s) and the desired ``xd, xd', xd''``: the kernels' arithmetic (compiled, or
        interpreted on a model without kernels).

        Raises
        ------
        numpy.linalg.LinAlgError
            When J is singular at q.
        """
        fam, P, W, compiled = self.blocks()
        ks = self.kernels if compiled else python_kernels(self.kernels)
        f = lambda a: np.ascontiguousarray(a, dtype=float)
        C = self.work()
        tau = np.empty(self.n)
        if not ks.context(fam, P, W, self.params, f(q), f(xd), f(xd1), np.inf, C, np.zeros(2)):
            raise np.linalg.LinAlgError("Singular matrix")
        if not ks.torque(fam, P, W, self.params, f(xd1), f(xd2), f(q), f(qh), f(qh_dot), C, tau):
            raise np.linalg.LinAlgError("Singular matrix")
        return tau

    #: the desired trajectory, for :meth:`context` at a time (set by the build)
    trajectory: Any = None

    def context(
        self, t: float, q: Array, reference: tuple[Array, Array, Array] | None = None
    ) -> Any:
        """The task quantities (a :class:`~robotfb.control.task_space.TaskContext`) at time
        ``t`` (s) and reading ``q`` (rad) from the ``context`` kernel; ``reference`` is ``(xd,
        xd', xd'')`` at t when already evaluated (else the ``trajectory``'s).

        Raises
        ------
        numpy.linalg.LinAlgError
            When J is singular at q.
        """
        from robotfb.control.task_space import TaskContext

        xd, xd1, xd2 = self.trajectory.derivatives(t, 2) if reference is None else reference
        fam, P, W, compiled = self.blocks()
        ks = self.kernels if compiled else python_kernels(self.kernels)
        f = lambda a: np.ascontiguousarray(a, dtype=float)
        C = self.work()
        if not ks.context(fam, P, W, self.params, f(q), f(xd), f(xd1), np.inf, C, np.zeros(2)):
            raise np.linalg.LinAlgError("Singular matrix")
        return TaskContext(t, C.x, C.J, f(xd), f(xd1), f(xd2), C.e, C.w)

    def torque(self, ctx: Any, q: Array, qh: Array, qh_dot: Array) -> Array:
        """The torque, N m, at the context ``ctx`` of :meth:`context` (:meth:`step`)."""
        return self.step(q, qh, qh_dot, ctx.xd, ctx.xd1, ctx.xd2)

    def describe(self) -> dict[str, Any]:
        """Parameters for the settings table (subclasses add theirs)."""
        return {"null space": self.describe_null()}
