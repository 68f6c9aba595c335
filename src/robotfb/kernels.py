"""Compiled kernels: the one implementation of each block, and the records they exchange.

Every block of the closed loop (observer, controller, sensing, actuation, integrator, stop
rules, robot family) owns its arithmetic as small pure functions compiled by numba, written
with :func:`kernel`, over a parameter record (a namedtuple with named fields). The Python
classes users see build the record and call the same functions, and the compiled driver of
:mod:`robotfb.sim.driver` composes them: a Python-side step and a compiled step are the same
code.

Kernel sets are passed to the driver as namedtuples of kernels (numba compiles the driver once
per combination and keeps it in its on-disk cache). numba keys that cache on the argument
types, and a kernel's type includes an identifier that numba draws at random in each process;
:func:`kernel` gives every kernel a stable identifier (its module, name and the digest of the
sources it is made of) and a cache keyed by those sources (:mod:`robotfb.cache_guard`), so that
a cached driver is found again by a new process, and only while its kernels' sources are the
same. Plugin packages write their kernels with it too.
"""

from __future__ import annotations

from collections import namedtuple
from collections.abc import Callable
from typing import Any

from numba import njit

from robotfb import cache_guard

#: The kernel set of a robot family. Every kernel takes the family's parameter record ``P``
#: and its scratch record ``W`` (made by the family's ``work(P)`` in Python):
#:
#: - ``prepare(P, W, q)``: evaluate what depends on the configuration q (kinematics, link
#:   inertias) into W; the kernels below read it;
#: - ``task(P, W, xd, x, e)``: task position ``x = f(q)`` (1) and error ``e`` (23) of xd;
#: - ``jacobian(P, W, J)``: ``J(q)`` (3), (m, n);
#: - ``near_singular(P, W, J, max_cond, info)``: True when ``sigma_min <= sigma_max /
#:   max_cond``, writing cond(J) and sigma_min into ``info[0:2]`` (the family computes the
#:   singular values and ends in :func:`robotfb.robots.linalg.singular_rule`);
#: - ``solve(P, W, J, b, out)``: ``out = J^{-1} b`` (or the robot's damped pseudo-inverse);
#:   False when the matrix is exactly singular;
#: - ``jdot_w(P, W, v, w, out)``: ``Jdot(q, v) w``, (m,);
#: - ``mass(P, W, M)``: ``M(q)`` of (12);
#: - ``bias(P, W, v, w, out)``: ``Vm(q, v) w + G(q)`` of (12);
#: - ``friction(P, v, out)``: ``Fd v``;
#: - ``base(P, W, q)``: the plant integrator is about to take a step from q (a family may
#:   cache terms at q for the stages);
#: - ``accel(P, W, q, dq, v, tau, qdd)``: forward dynamics (12) at ``(q + dq, v, tau)``;
#:   False when M(q + dq) could not be factorised (not positive definite).
Family = namedtuple(
    "Family",
    "prepare task jacobian near_singular solve jdot_w mass bias friction base accel",
)

#: The kernel set of an observer:
#:
#: - ``init(P, q0, qh0, aux0, st)``: initial state into ``st`` from the first reading;
#: - ``step(P, st, inp, qh, qhd, work)``: the estimates of this sample into ``qh``, ``qhd``
#:   and ``st`` advanced to the next sample; ``inp`` is an :data:`ObserverInput`, ``work``
#:   scratch of the observer's ``work_size``.
ObserverKernels = namedtuple("ObserverKernels", "init step")

#: What an observer may read at a sample (all arrays of length n):
#:
#: - ``q``: the measured joint position (rad);
#: - ``w``: ``J^{-1}(q)(xd' + alpha e)`` (rad/s), the controller's quantity of (25), (28);
#: - ``tau_prev``: the torque applied over the previous sample (N m);
#: - ``dq_true``: the plant's true velocity (rad/s), filled only for an observer that declares
#:   ``"true_velocity"`` in its ``inputs`` (NaN otherwise);
#: - ``acc``: the controller model's acceleration (12) at ``(q, st[n:2n], tau_prev)``, filled
#:   only for an observer that declares ``"model_acceleration"`` (NaN otherwise).
ObserverInput = namedtuple("ObserverInput", "q w tau_prev dq_true acc")


def kernel(fn: Callable[..., Any] | None = None, **options: Any) -> Any:
    """Compile ``fn`` as a kernel: ``numba.njit(error_model="numpy", no_cfunc_wrapper=True,
    _nrt=False)`` with a stable identity and an on-disk cache keyed by its sources
    (:func:`robotfb.cache_guard.keyed`; ``cache=False`` turns the cache off). Use as
    ``@kernel`` or ``@kernel(nogil=True)``.

    - Kernels write into arrays they are given and allocate nothing, so they compile without
      numba's reference counting (``_nrt=False``): a view such as ``W.B6[1]`` then costs no
      atomic increments (with them the URDF loop's step was 15% slower). A kernel that
      allocates (``np.zeros`` inside) fails to compile with a TypingError; one that must
      allocate is written ``@kernel(_nrt=True)`` and kept out of the driver's loop.
    - Kernels are called from Python and from other kernels, never as C function pointers,
      so numba's C-callable wrapper is not generated (about a tenth of the code numba
      compiles for the URDF driver on a first run).
    """

    def wrap(f: Callable[..., Any]) -> Any:
        opts = {
            "error_model": "numpy",
            "no_cfunc_wrapper": True,
            "_nrt": False,
            **options,
        }
        cached = bool(opts.pop("cache", True))  # numba's file cache replaced by a keyed one
        return cache_guard.keyed(njit(cache=False, **opts)(f), cached)

    return wrap(fn) if fn is not None else wrap


def has_kernels(obj: Any) -> bool:
    """True when a robot or observer ships compiled kernels: its ``kernels`` (declared None by
    :class:`~robotfb.robots.base.RobotBase` and :class:`~robotfb.observers.base.ObserverBase`)
    is set. The compiled engine's gate, :func:`robotfb.sim.engine.unsupported`, asks this of
    every block."""
    return obj.kernels is not None
