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

import numpy as np
from llvmlite import ir
from numba import njit, typeof
from numba.core import callconv, cgutils, types
from numba.core.extending import (
    NativeValue,
    intrinsic,
    lower_builtin,
    models,
    register_model,
    typeof_impl,
    unbox,
)
from numba.core.typing import Signature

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
#
# Three numba types, each a 64-bit integer in compiled code (so that they are passed alike):
# a bound kernel (BoundType: the kernel's address; typed by its signature only), a record behind
# a pointer as the driver sees it (ErasedType: one type for every record) and the same pointer
# as a trampoline sees it (PackedType: typed by the record).


class BoundType(types.Callable):
    """The numba type of a :class:`Bound` kernel: its signature only (no kernel identity)."""

    def __init__(self, argtypes: tuple[Any, ...], restype: Any, by_ref: bool = False) -> None:
        self.argtypes = tuple(argtypes)
        self.restype = restype
        self.by_ref = by_ref
        ref = " by reference" if by_ref else ""
        super().__init__(f"bound({', '.join(map(str, self.argtypes))}){ref} -> {restype}")

    @property
    def key(self) -> Any:
        return (self.argtypes, self.restype, self.by_ref)

    def get_call_type(self, context: Any, args: Any, kws: Any) -> Any:
        if kws or tuple(args) != self.argtypes:
            return None
        return Signature(self.restype, self.argtypes, recvr=self)

    def get_call_signatures(self) -> Any:
        return [Signature(self.restype, self.argtypes, None)], False

    def get_impl_key(self, sig: Any) -> Any:
        return type(self)


class ErasedType(types.Type):
    """A parameter record behind a pointer, as the driver sees it (:class:`Packed`)."""

    def __init__(self) -> None:
        super().__init__("erased_record")


class PackedType(types.Type):
    """A parameter record behind a pointer, as its trampoline sees it: the record's type and
    the kernel (a numba Dispatcher type) the trampoline calls with it."""

    def __init__(self, record: Any, fnty: Any) -> None:
        self.record = record
        self.fnty = fnty
        super().__init__(f"packed({record}) for {fnty}")

    @property
    def key(self) -> Any:
        return (self.record, self.fnty)


class RefType(types.Type):
    """A value the caller passes by its address (a trampoline's argument after the record)."""

    def __init__(self, of: Any) -> None:
        self.of = of
        super().__init__(f"ref({of})")

    @property
    def key(self) -> Any:
        return self.of


class _Int64Model(models.PrimitiveModel):
    def __init__(self, dmm: Any, fe_type: Any) -> None:
        super().__init__(dmm, fe_type, ir.IntType(64))


for _t in (BoundType, ErasedType, PackedType, RefType):
    register_model(_t)(_Int64Model)


class Bound:
    """A kernel compiled for one signature, that the compiled driver calls through its
    address (an indirect call) instead of compiling its code into the driver.

    The driver compiled over bound kernels holds none of their code: its type (and its cache
    key) names their signatures only, so every kernel compiles once per signature (once per
    robot family, once per observer) and is reused by every combination. Called from
    Python, a bound kernel calls the kernel.

    Parameters
    ----------
    fn : numba dispatcher
        The kernel (made with :func:`kernel`).
    argtypes : tuple of numba types
        The types of the arguments it is called with (see :func:`robotfb.sim.driver.bind`).
    seen_as : tuple of numba types, optional
        The argument types the caller declares, when they differ from ``argtypes`` in name only
        (an :class:`ErasedType` for a :class:`PackedType`: the same 64-bit value).
    by_ref : bool
        The caller passes every argument after the first by its address (``argtypes`` then
        declares them as :class:`RefType`): one 64-bit value each, not every field of every
        array.
    """

    __slots__ = ("address", "argtypes", "kernel", "numba_type", "restype")

    def __init__(
        self,
        fn: Any,
        argtypes: tuple[Any, ...],
        seen_as: tuple[Any, ...] | None = None,
        by_ref: bool = False,
    ) -> None:
        argtypes = tuple(argtypes)
        fn.compile(argtypes)  # loaded from the cache, or compiled once per signature
        cres = fn.overloads[argtypes]
        self.kernel = fn
        self.argtypes = argtypes
        self.restype = cres.signature.return_type
        self.address = int(cres.library.get_pointer_to_function(cres.fndesc.llvm_func_name))
        self.numba_type = BoundType(seen_as or argtypes, self.restype, by_ref)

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
        self.kernel = fn

    def __call__(self, *args: Any) -> Any:
        return self.kernel(*args)


class UnboundType(types.Opaque):
    """The numba type of an :class:`Unbound` slot (one for all)."""

    def __init__(self) -> None:
        super().__init__("unbound_kernel")


register_model(UnboundType)(models.OpaqueModel)


class Packed:
    """A parameter record behind one pointer, with the address of the kernel that reads it:
    the driver passes it as an :class:`ErasedType` (one type for every record), so that a
    block whose record is packed (the observer) costs the driver nothing: the block's
    trampoline (:func:`packed`) unpacks the record and calls the kernel.

    The buffer holds the kernel's address and the record as compiled code holds it (the
    addresses of its arrays): the record is kept here, alive, as long as the buffer."""

    __slots__ = ("address", "buffer", "record")

    def __init__(self, record: Any, kernel: Bound) -> None:
        rt = kernel.argtypes[0]
        if rt not in _SIZES:
            from numba.core.registry import cpu_target

            ctx = cpu_target.target_context
            _SIZES[rt] = ctx.get_abi_sizeof(ctx.get_value_type(rt))
        size = _SIZES[rt]
        self.record = record
        self.buffer = np.zeros(8 + size, dtype=np.uint8)
        _pack(self.buffer, record, kernel.address)
        self.address = int(self.buffer.ctypes.data)


_SIZES: dict[Any, int] = {}


def packed(step: Bound, record: Any) -> tuple[Bound, Packed]:
    """``step`` (bound with ``record`` as its first argument) behind a trampoline that takes
    the record packed: returns the trampoline, typed for the driver with an
    :class:`ErasedType` first argument, and the :class:`Packed` record to pass it."""
    pk = Packed(record, step)
    rest = step.argtypes[1:]
    handle = PackedType(step.argtypes[0], typeof(step.kernel))
    key = (handle, rest)
    if key not in _BOUND:
        refs = tuple(RefType(t) for t in rest)
        _BOUND[key] = Bound(_TRAMPOLINES[len(rest)], (handle, *refs), seen_as=(ErasedType(), *rest),
                            by_ref=True)  # fmt: skip
    return _BOUND[key], pk


#: the trampolines made in this process, by their argument types
_BOUND: dict[Any, Bound] = {}


@typeof_impl.register(Bound)
def _typeof_bound(val: Bound, c: Any) -> Any:
    return val.numba_type


@typeof_impl.register(Unbound)
def _typeof_unbound(val: Unbound, c: Any) -> Any:
    return UnboundType()


@typeof_impl.register(Packed)
def _typeof_packed(val: Packed, c: Any) -> Any:
    return ErasedType()


def _unbox_address(typ: Any, obj: Any, c: Any) -> Any:
    a = c.pyapi.object_getattr_string(obj, "address")
    v = c.pyapi.long_as_longlong(a)
    c.pyapi.decref(a)
    return NativeValue(v, is_error=c.pyapi.c_api_error())


unbox(BoundType)(_unbox_address)
unbox(ErasedType)(_unbox_address)


@unbox(UnboundType)
def _unbox_unbound(typ: Any, obj: Any, c: Any) -> Any:
    return NativeValue(c.context.get_constant_null(typ))


def _call_at(context: Any, builder: Any, address: Any, restype: Any, argtys: Any, args: Any) -> Any:
    """Call the kernel at ``address`` (an i64) with numba's internal calling convention (what
    a direct call of the kernel emits), propagating its error status."""
    cc = context.call_conv
    fnty = cc.get_function_type(restype, argtys)
    fn = builder.inttoptr(address, fnty.as_pointer())
    retty = cc.get_return_type(restype).pointee
    ret = cgutils.alloca_once(builder, retty)
    builder.store(cgutils.get_null_value(retty), ret)
    exc = cgutils.alloca_once(builder, ir.PointerType(callconv.excinfo_t), name="excinfo")
    packed_args = list(cc._get_arg_packer(argtys).as_arguments(builder, args))
    code = builder.call(fn, [ret, exc, *packed_args])
    status = cc._get_return_status(builder, code, builder.load(exc))
    with cgutils.if_unlikely(builder, status.is_error):
        cc.return_status_propagate(builder, status)
    return context.get_returned_value(builder, restype, builder.load(ret))


@lower_builtin(BoundType, BoundType, types.VarArg(types.Any))
def _call_bound(context: Any, builder: Any, sig: Any, args: Any) -> Any:
    fnty, argtys, vals = sig.args[0], sig.args[1:], list(args[1:])
    if fnty.by_ref:  # the first as it is, the others by their address
        for i in range(1, len(vals)):
            slot = cgutils.alloca_once(builder, context.get_value_type(argtys[i]))
            builder.store(vals[i], slot)
            vals[i] = builder.ptrtoint(slot, ir.IntType(64))
        argtys = (argtys[0], *(RefType(t) for t in argtys[1:]))
    return _call_at(context, builder, args[0], sig.return_type, argtys, vals)


def _record_pointer(context: Any, builder: Any, base: Any, record: Any) -> tuple[Any, Any]:
    """The i64* at ``base`` (the kernel's address) and the record's pointer after it."""
    head = builder.inttoptr(base, ir.IntType(64).as_pointer())
    rec = builder.gep(head, [ir.Constant(ir.IntType(32), 1)])
    return head, builder.bitcast(rec, context.get_value_type(record).as_pointer())


@intrinsic
def _store_packed(typingctx: Any, buf: Any, record: Any, address: Any) -> Any:
    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        data = context.make_array(buf)(context, builder, args[0]).data
        base = builder.ptrtoint(data, ir.IntType(64))
        head, rec = _record_pointer(context, builder, base, record)
        builder.store(builder.sext(args[2], ir.IntType(64)) if args[2].type.width < 64
                      else args[2], head)  # fmt: skip
        builder.store(args[1], rec)
        return context.get_dummy_value()

    return types.none(buf, record, address), codegen


@intrinsic
def _call_packed(typingctx: Any, handle: Any, args: Any) -> Any:
    # a direct call of the kernel (compiled into the trampoline, where LLVM may inline it)
    refs = args.types
    ksig = typingctx.resolve_function_type(handle.fnty, (handle.record, *(r.of for r in refs)), {})

    def codegen(context: Any, builder: Any, sig: Any, llargs: Any) -> Any:
        _, rec = _record_pointer(context, builder, llargs[0], handle.record)
        rest = []
        for i, r in enumerate(refs):
            ptr = builder.extract_value(llargs[1], i)
            typed = builder.inttoptr(ptr, context.get_value_type(r.of).as_pointer())
            rest.append(builder.load(typed))
        impl = context.get_function(handle.fnty, ksig)
        return impl(builder, [builder.load(rec), *rest])

    return ksig.return_type(handle, args), codegen


@kernel
def _pack(buf, record, address):
    """Write ``address`` and ``record`` into ``buf`` (a :class:`Packed` buffer)."""
    _store_packed(buf, record, address)


@kernel
def _trampoline5(handle, a, b, c, d, e):
    """Call the kernel of a :class:`Packed` record with the record and five arguments."""
    return _call_packed(handle, (a, b, c, d, e))


#: the trampoline of each number of arguments after the record
_TRAMPOLINES = {5: _trampoline5}
