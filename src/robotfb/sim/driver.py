"""The one driver of the sampled closed loop, composing the blocks' kernels.

At each sample ``t_k = k dt`` (see :mod:`robotfb.sim.simulate` for the block diagram): the
reading (:func:`robotfb.sim.sensing.sense`), the controller's task context and torque (its
kernels, :data:`robotfb.control.base.ControllerKernels`; the paper's (37) by default), the
observer's step, saturation, the online metrics and the
recorded row, then ``substeps`` plant steps (:mod:`robotfb.sim.integrators`) and the stop rules
(:mod:`robotfb.sim.stop`). The robot families (controller model and plant) and the observer
are arguments: namedtuples of their kernels (:data:`robotfb.kernels.Family`,
:data:`robotfb.kernels.ObserverKernels`).

:func:`run_chunk` runs a stretch of samples and returns, so the caller gets control back about
every 0.2 s (progress, Ctrl-C) and memory stays bounded (the trajectory and the noise are
evaluated per chunk, the recorded series decimated to at most :data:`MAX_RECORDED` rows). It is
compiled by numba once per combination of kernel types (kept in numba's on-disk cache), or, when
a block has no kernels (a plugin written in Python), interpreted: the same source with the
blocks' Python functions (:func:`python_chunk`).
"""

from __future__ import annotations

import math
import types
from collections import namedtuple
from typing import Any

import numpy as np

from robotfb.kernels import ObserverInput, kernel
from robotfb.sim import integrators, online, stop
from robotfb.sim.actuator import actuate
from robotfb.sim.integrators import euler, rk4
from robotfb.sim.online import update
from robotfb.sim.sensing import saturate, sense
from robotfb.sim.stop import check_state, finite

#: at most this many recorded rows (the series is decimated beyond; stated in the settings)
MAX_RECORDED = 200_000

#: ``n_steps`` (sample periods), ``dt``, ``h = dt / substeps`` (s), ``sub``, ``integ`` (RK4 or
#: EULER), ``every`` (record every k-th sample), ``bound``, ``max_cond``, ``alpha``,
#: ``use_lim``, ``truth`` (the reading is not exact: evaluate x, e at the plant's q),
#: ``needs_true`` / ``needs_acc`` (the observer reads the true velocity / model acceleration),
#: ``transient`` (s, for the metrics), ``act`` (actuator dynamics between command and plant)
LoopParams = namedtuple(
    "LoopParams",
    "n_steps dt h sub integ every bound max_cond alpha use_lim truth needs_true needs_acc "
    "transient act",
)
#: kernel sets: the controller's model family, the plant family, the observer, the controller
#: (:data:`robotfb.control.base.ControllerKernels`)
Kernels = namedtuple("Kernels", "model plant observer controller")
#: parameter records: loop, model, plant, observer, sensor, ``Kc`` (n), torque ``limit`` (n),
#: actuator (:data:`robotfb.sim.actuator.ActuatorParams`), the controller's record
Params = namedtuple("Params", "loop model plant observer sensor Kc limit act controller")
#: scratch: model and plant family scratch (the same record when the families are the same),
#: integrator and controller scratch
Scratch = namedtuple("Scratch", "model plant integ control")
#: the loop's state between chunks: plant ``q, v``, torque, estimates, observer state ``st``,
#: reading ``qm``, delay ring ``line``, observer scratch, ``nan`` (n NaN), model acceleration
#: ``acc``, ``zero`` (n), ``info`` (stop values), true ``xt, et``, and ``cnt`` (int64: next
#: sample, next recorded row, stop code, stop sample), ``ta``: the torque the actuators apply
#: (with actuator dynamics; NaN before the first command)
LoopState = namedtuple(
    "LoopState", "q v tau qh qhd st qm line owork nan acc zero info xt et cnt ta"
)
#: recorded rows: time, sample index, series, and the running sum of |e|^2 (online metrics)
Records = namedtuple("Records", "T K Q DQ QH DQH X XD E TAU E2")
#: one chunk's inputs: trajectory rows and noise draws of its samples
Chunk = namedtuple("Chunk", "XD XD1 XD2 noise")


# (NRT, numba's reference counting, is off in every kernel: the loop allocates nothing, and
# with it on, every array of the records passed to an inlined kernel with a branch costs a
# pair of atomic reference-count calls per sample; measured: 3 ns -> 100 ns for a 2x2 solve)
@kernel(nogil=True)
def run_chunk(K, P, S, X, O, R, T, k_end):
    """Samples ``X.cnt[0] .. k_end - 1`` (at most); returns the stop code (``stop.OK`` when
    the chunk ran through). Row ``r`` of ``T`` belongs to sample ``X.cnt[0] + r``."""
    L = P.loop
    n = X.q.size
    C = S.control
    dq_in = X.v if L.needs_true else X.nan
    acc_in = X.acc if L.needs_acc else X.nan
    inp = ObserverInput(X.qm, C.w, X.tau, dq_in, acc_in)
    k0 = X.cnt[0]
    j = X.cnt[1]
    code = stop.OK
    stop_k = -1
    k = k0
    while k < k_end:
        r = k - k0
        t = k * L.dt
        sense(P.sensor, k, X.q, T.noise[r], X.line, X.qm)
        if not K.controller.context(
            K.model,
            P.model,
            S.model,
            P.controller,
            X.qm,
            T.XD[r],
            T.XD1[r],
            L.max_cond,
            C,
            X.info,
        ):
            code, stop_k = stop.SINGULAR, k
            break
        if L.needs_acc:  # the model's acceleration at (q, vh) under the previous torque
            if not K.model.accel(P.model, S.model, X.qm, X.zero, X.st[n : 2 * n], X.tau, X.acc):
                X.acc[:] = np.nan
        K.observer.step(P.observer, X.st, inp, X.qh, X.qhd, X.owork)
        if not K.controller.torque(K.model, P.model, S.model, P.controller, T.XD1[r], T.XD2[r],
                                   X.qm, X.qh, X.qhd, C, X.tau):  # fmt: skip
            code, stop_k = stop.SINGULAR, k
            break
        if L.use_lim:
            saturate(P.limit, X.tau)
        xt, et = C.x, C.e
        if L.truth:  # x and e at the plant's q
            K.plant.prepare(P.plant, S.plant, X.q)
            K.plant.task(P.plant, S.plant, T.XD[r], X.xt, X.et)
            xt, et = X.xt, X.et
        update(O, t, et, X.q, X.qh, X.v, X.qhd, X.tau, L.transient)
        if k % L.every == 0:
            R.T[j] = t
            R.K[j] = k
            R.E2[j] = O.acc[online.SUM_E2]
            for i in range(n):
                R.Q[j, i], R.DQ[j, i], R.QH[j, i] = X.q[i], X.v[i], X.qh[i]
                R.DQH[j, i], R.TAU[j, i] = X.qhd[i], X.tau[i]
            for i in range(et.size):
                R.X[j, i], R.XD[j, i], R.E[j, i] = xt[i], T.XD[r, i], et[i]
            j += 1
        if not finite(X.tau):
            code, stop_k = stop.NONFINITE_TAU, k
            break
        if k == L.n_steps:
            k += 1
            break
        ok = True
        tp = X.tau
        for _ in range(L.sub):
            if L.act:  # the applied torque lags the command
                actuate(P.act, X.tau, X.ta)
                tp = X.ta
            if L.integ == integrators.RK4:
                ok = rk4(K.plant, P.plant, S.plant, X.q, X.v, tp, L.h, S.integ)
            else:
                ok = euler(K.plant, P.plant, S.plant, X.q, X.v, tp, L.h, S.integ)
            if not ok:
                break
        if not ok:
            code, stop_k = stop.MASS_NOT_PD, k
            break
        code = check_state(X.q, X.v, X.st, L.bound, X.info)
        if code != stop.OK:
            stop_k = k + 1
            break
        k += 1
    if code == stop.OK:
        X.cnt[0] = k
    else:
        X.cnt[0] = L.n_steps + 1
    X.cnt[1] = j
    X.cnt[2] = code
    X.cnt[3] = stop_k
    return code


def bind(K: Kernels, P: Params, S: Scratch, X: LoopState) -> tuple[Kernels, Params]:
    """``K`` with every kernel :func:`run_chunk` calls bound (:class:`robotfb.kernels.Bound`)
    to the argument types it passes, and the slots it never calls
    (:class:`robotfb.kernels.Unbound`) out of its type.

    The compiled driver then calls each kernel through its address: the kernels compile
    once per signature (per robot family, per observer), and each combination of records
    costs one small driver. The argument lists here are the calls of :func:`run_chunk`,
    :func:`robotfb.control.task_space.task_context`, :func:`~robotfb.control.task_space.torque`
    and the integrators (a mismatch is a typing error of the driver naming the call). A kernel
    set without numba kernels, or a field of ``K`` not listed here, is passed unchanged (its
    kernels are then compiled into the driver, as a direct call)."""
    from numba import typeof

    from robotfb.kernels import Bound, Unbound, packed

    C, n = S.control, X.q.size
    row = np.zeros((1, C.x.size))[0]  # a row of a chunk's trajectory (T.XD[r])

    def bound(fn: Any, *args: Any) -> Any:
        if not hasattr(fn, "overloads"):  # not a numba kernel
            return fn
        key = (fn, tuple(typeof(a) for a in args))
        if key not in _BOUND:
            _BOUND[key] = Bound(*key)
        return _BOUND[key]

    def unbound(fn: Any) -> Any:
        return Unbound(fn) if hasattr(fn, "overloads") else fn

    model, plant = K.model, K.plant
    if BIND_FAMILIES:
        M, PM, WM = K.model, P.model, S.model
        model = M._replace(
            prepare=bound(M.prepare, PM, WM, X.qm),
            task=bound(M.task, PM, WM, row, C.x, C.e),
            jacobian=bound(M.jacobian, PM, WM, C.J),
            near_singular=bound(M.near_singular, PM, WM, C.J, P.loop.max_cond, X.info),
            solve=bound(M.solve, PM, WM, C.J, C.b, C.w),
            jdot_w=bound(M.jdot_w, PM, WM, X.qhd, C.w, C.jd),
            mass=bound(M.mass, PM, WM, C.M),
            bias=bound(M.bias, PM, WM, X.qhd, C.w, C.cw),
            friction=bound(M.friction, PM, X.qhd, C.fq),
            base=unbound(M.base),
            accel=bound(M.accel, PM, WM, X.qm, X.zero, X.st[n : 2 * n], X.tau, X.acc),
        )
        G, PP, WP, SI = K.plant, P.plant, S.plant, S.integ
        plant = G._replace(
            prepare=bound(G.prepare, PP, WP, X.q),
            task=bound(G.task, PP, WP, row, X.xt, X.et),
            base=bound(G.base, PP, WP, X.q),
            accel=bound(G.accel, PP, WP, X.q, SI[0], X.v, X.tau, SI[1]),
            **{f: unbound(getattr(G, f)) for f in
               ("jacobian", "near_singular", "solve", "jdot_w", "mass", "bias", "friction")},
        )  # fmt: skip
    O = K.observer
    inp = ObserverInput(X.qm, C.w, X.tau, X.nan, X.nan)
    step = bound(O.step, P.observer, X.st, inp, X.qh, X.qhd, X.owork)
    if isinstance(step, Bound) and PACK_OBSERVER:  # one driver for every observer
        step, rec = packed(step, P.observer)
        P = P._replace(observer=rec)
    observer = O._replace(init=unbound(O.init), step=step)
    return K._replace(model=model, plant=plant, observer=observer), P


#: call the robot families' kernels through their addresses too (off: they are compiled into
#: the driver of each family, where LLVM inlines them; bound, every kernel call passes its
#: records' arrays one by one, measured 2-2.6x the time per step: benchmarks/bench_compile.py)
BIND_FAMILIES = False
#: the kernels bound in this process, by kernel and argument types
_BOUND: dict[Any, Any] = {}
#: pass the observer's record behind a pointer (:func:`robotfb.kernels.packed`): the driver's
#: type is then the same for every observer (one driver per robot family)
PACK_OBSERVER = True

_PY_CHUNK: list[Any] = []


def python_chunk() -> Any:
    """:func:`run_chunk` interpreted: its source with every kernel it calls replaced by the
    kernel's Python function (so blocks without kernels can take part)."""
    if not _PY_CHUNK:
        g = dict(run_chunk.py_func.__globals__)
        for f in (sense, saturate, update, finite, check_state, rk4, euler, actuate):
            g[f.py_func.__name__] = f.py_func
        f = run_chunk.py_func
        _PY_CHUNK.append(types.FunctionType(f.__code__, g, f.__name__, f.__defaults__))
    return _PY_CHUNK[0]


#: at most this many samples per chunk (its trajectory rows and noise: ~25 MB for 6 task rows)
MAX_CHUNK = 1 << 18


def chunk_rows(rate: float | None, left: int) -> int:
    """Samples of the next chunk: about 0.2 s of wall time at ``rate`` samples/s."""
    if rate is None:
        return min(left, 2000)
    return int(min(left, max(1000, min(rate * 0.2, MAX_CHUNK))))


def record_every(n_steps: int, asked: int) -> int:
    """The recording stride: the one asked, or larger so that at most MAX_RECORDED rows are
    kept."""
    return max(asked, math.ceil((n_steps + 1) / MAX_RECORDED))
