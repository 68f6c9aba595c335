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


# ----------------------------------------------------------------------------------------------
# Bound kernels: called by the driver through their address (compiled once, never inlined)


class Bound:
    """A kernel compiled for one signature, that the compiled driver calls through its
    address (an indirect call) instead of inlining its code.

    The driver compiled over bound kernels holds none of their code: its type (and its cache
    key) is the kernels' signatures only, so every kernel compiles once per signature (once
    per robot family, once per observer) and is reused by every combination, and a driver is
    one small specialisation per combination of record types. Called from Python, a bound
    kernel calls the kernel.

    Parameters
    ----------
    fn : numba dispatcher
        The kernel (made with :func:`kernel`).
    argtypes : tuple of numba types
        The types of the arguments the driver passes (see :func:`robotfb.sim.driver.bind`).
    """

    __slots__ = ("address", "argtypes", "kernel", "numba_type")

    def __init__(self, fn: Any, argtypes: tuple[Any, ...]) -> None:
        argtypes = tuple(argtypes)
        fn.compile(argtypes)  # loaded from the cache, or compiled once per signature
        cres = fn.overloads[argtypes]
        self.kernel = fn
        self.argtypes = argtypes
        self.address = int(cres.library.get_pointer_to_function(cres.fndesc.llvm_func_name))
        self.numba_type = BoundType(argtypes, cres.signature.return_type)

    def __call__(self, *args: Any) -> Any:
        return self.kernel(*args)

    def __repr__(self) -> str:
        return f"Bound({self.kernel.py_func.__qualname__}, {self.numba_type})"


class Unbound:
    """A slot of a kernel set that the driver never calls (e.g. the controller model's
    ``base``): it takes no part in the driver's type. Called from Python, it calls the
    kernel."""

    __slots__ = ("kernel",)

    def __init__(self, fn: Any) -> None:
        _ensure()
        self.kernel = fn

    def __call__(self, *args: Any) -> Any:
        return self.kernel(*args)


def _bound_types() -> tuple[Any, Any]:
    """The numba types of :class:`Bound` and :class:`Unbound` (registered on first use)."""
    from llvmlite import ir
    from numba.core import callconv, cgutils, types
    from numba.core.extending import (
        NativeValue,
        lower_builtin,
        models,
        register_model,
        typeof_impl,
        unbox,
    )
    from numba.core.typing import Signature

    class _BoundType(types.Callable):
        def __init__(self, argtypes: tuple[Any, ...], restype: Any) -> None:
            self.argtypes = tuple(argtypes)
            self.restype = restype
            super().__init__(f"bound({', '.join(map(str, argtypes))}) -> {restype}")

        @property
        def key(self) -> Any:
            return (self.argtypes, self.restype)

        def get_call_type(self, context: Any, args: Any, kws: Any) -> Any:
            if kws or tuple(args) != self.argtypes:
                return None
            return Signature(self.restype, self.argtypes, recvr=self)

        def get_call_signatures(self) -> Any:
            return [Signature(self.restype, self.argtypes, None)], False

        def get_impl_key(self, sig: Any) -> Any:
            return type(self)

    class _UnboundType(types.Opaque):
        def __init__(self) -> None:
            super().__init__("unbound_kernel")

    @register_model(_BoundType)
    class _BoundModel(models.PrimitiveModel):
        def __init__(self, dmm: Any, fe_type: Any) -> None:
            super().__init__(dmm, fe_type, ir.IntType(64))

    register_model(_UnboundType)(models.OpaqueModel)

    @typeof_impl.register(Bound)
    def _typeof_bound(val: Bound, c: Any) -> Any:
        return val.numba_type

    @typeof_impl.register(Unbound)
    def _typeof_unbound(val: Unbound, c: Any) -> Any:
        return _UnboundType()

    @unbox(_BoundType)
    def _unbox_bound(typ: Any, obj: Any, c: Any) -> Any:
        a = c.pyapi.object_getattr_string(obj, "address")
        v = c.pyapi.long_as_longlong(a)
        c.pyapi.decref(a)
        return NativeValue(v, is_error=c.pyapi.c_api_error())

    @unbox(_UnboundType)
    def _unbox_unbound(typ: Any, obj: Any, c: Any) -> Any:
        return NativeValue(c.context.get_constant_null(typ))

    @lower_builtin(_BoundType, _BoundType, types.VarArg(types.Any))
    def _call_bound(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        # the internal calling convention of numba (what a direct call of the kernel emits),
        # through the address the value holds
        cc = context.call_conv
        resty, argtys = sig.return_type, sig.args[1:]
        fnty = cc.get_function_type(resty, argtys)
        fn = builder.inttoptr(args[0], fnty.as_pointer())
        retty = cc.get_return_type(resty).pointee
        ret = cgutils.alloca_once(builder, retty)
        builder.store(cgutils.get_null_value(retty), ret)
        exc = cgutils.alloca_once(builder, ir.PointerType(callconv.excinfo_t), name="excinfo")
        packed = list(cc._get_arg_packer(argtys).as_arguments(builder, args[1:]))
        code = builder.call(fn, [ret, exc, *packed])
        status = cc._get_return_status(builder, code, builder.load(exc))
        with cgutils.if_unlikely(builder, status.is_error):
            cc.return_status_propagate(builder, status)
        return context.get_returned_value(builder, resty, builder.load(ret))

    return _BoundType, _UnboundType


_TYPES: list[Any] = []


def _ensure() -> None:
    if not _TYPES:
        _TYPES.extend(_bound_types())


def BoundType(argtypes: tuple[Any, ...], restype: Any) -> Any:
    """The numba type of a :class:`Bound` kernel: its signature only."""
    _ensure()
    return _TYPES[0](argtypes, restype)
