"""Running a built :class:`~robotfb.sim.build.Setup` on the driver of :mod:`robotfb.sim.driver`.

Two engines run the same driver source:

- ``fast`` (compiled): every block has kernels (the controller model's and the plant's robot
  families, the observer); numba compiles the driver for their combination once and keeps it in
  its on-disk cache (``__pycache__``). The kernels release the GIL, so
  :func:`robotfb.sim.batch.simulate_batch` runs several on threads.
- ``reference`` (the generic Python loop): the driver interpreted; blocks with kernels are
  called one by one from Python, blocks without (plugins written in Python) through their
  Python methods. About 100x slower; ``engine = "auto"`` takes it only when a block has no
  kernels.

Runs are refused up front (:class:`~robotfb.errors.ConfigError`) when their size is absurd: a
delay longer than the run, or an estimated run time over :data:`MAX_SECONDS`.
"""

from __future__ import annotations

import os
import time
from typing import Any

import numpy as np

from robotfb.config_toml import config_data
from robotfb.control.base import python_kernels
from robotfb.errors import ConfigError
from robotfb.kernels import ObserverKernels, has_kernels
from robotfb.robots.base import Array
from robotfb.sim import actuator, driver, integrators, online, precompile, stop
from robotfb.sim.build import Setup, task_dim
from robotfb.sim.result import SimResult

#: Bound kernels (:func:`robotfb.sim.driver.bind`): the observer's record behind a pointer and
#: its step behind a trampoline, so that a new observer compiles no driver (a further
#: observer's first run about 7x cheaper, docs/performance.md), at a per-sample cost of
#: 1.3-1.5x the inlined driver's on planar2 and 1.1x on UR5 (benchmarks/bench_compile.py);
#: results are bit for bit the same. ``ROBOTFB_BIND_KERNELS``: ``auto`` (default) binds the
#: runs its caller asks to (``bind=True``: compare with several observers; a library batch of
#: several observers where the slower samples cost less than the drivers saved,
#: :func:`robotfb.sim.batch.shared_driver`); single runs and sweeps keep the inlined driver.
#: ``1``: every compiled run bound; ``0``: none.
BIND_MODE = os.environ.get("ROBOTFB_BIND_KERNELS", "auto").strip().lower() or "auto"
if BIND_MODE not in ("auto", "0", "1"):
    BIND_MODE = "auto"
BIND_KERNELS = BIND_MODE == "1"
#: refuse a run whose lower-bound time estimate exceeds this, s
MAX_SECONDS = 6 * 3600.0
#: measured CPU time of one plant step at 2 joints (compiled, interpreted), s: planar2 in
#: benchmarks/step_cost.json (uv run python benchmarks/step_cost.py); the compiled cost grows
#: at least as (n / 2)^2 (ur5: 6 joints, 13x; panda: 7 joints, 29x), the interpreted one is
#: mostly Python overhead (ur5: 2.2x) and is not scaled
STEP_COST_MEASURED = (5.3e-7, 9.6e-5)
#: the estimate is a lower bound: the measured costs divided by this (a faster machine)
STEP_COST_SAFETY = 4.0
_STEP_COST = tuple(c / STEP_COST_SAFETY for c in STEP_COST_MEASURED)


def unsupported(setup: Setup) -> str | None:
    """Why the compiled engine cannot run this setup, or None when it can."""
    b = setup.blocks
    for role, block in (("robot", b.plant), ("model", b.model), ("observer", b.observer)):
        if not has_kernels(block):
            return f"{role} {block.name!r} has no compiled kernels"
    return None


def compiled(setup: Setup) -> bool:
    """Whether ``setup`` runs on the compiled driver: ``[simulation] engine`` and the blocks'
    kernels decide it here, for every caller (one run, a batch, the progress display).

    Raises
    ------
    robotfb.errors.ConfigError
        For ``engine = "fast"`` on a run with a block without kernels.
    """
    mode = setup.config.simulation.engine
    why = unsupported(setup)
    if mode == "fast" and why is not None:
        raise ConfigError(f'[simulation -> engine] "fast" is not available: {why}')
    return mode != "reference" and why is None


def _python_observer(obs: Any) -> ObserverKernels:
    """Kernel-shaped wrappers of an observer's Python ``init`` and ``step``."""

    def init(P: Any, q0: Array, qh0: Array, aux0: Array, st: Array) -> None:
        st[:] = obs.init(q0, qh0, aux0)

    def step(P: Any, st: Array, inp: Any, qh: Array, qhd: Array, work: Array) -> None:
        out = obs.step(st.copy(), inp)
        try:
            nxt, a, b = out
            st[:] = nxt
            qh[:] = a
            qhd[:] = b
        except (TypeError, ValueError) as exc:  # what the step returned, not robotfb's fault
            from robotfb import registry

            why = (
                f"its step returned {type(out).__name__} ({exc}); expected (state, qh, qh') of "
                f"sizes {st.size}, {qh.size}, {qhd.size}"
            )
            raise (registry.plugin_error(obs, why) or ValueError(why)) from None

    return ObserverKernels(init, step)


def _family(robot: Any) -> tuple[Any, Any, Any]:
    if has_kernels(robot):
        return robot.kernels, robot.params, robot.work()
    from robotfb.robots.adapter import python_family

    return python_family(robot)


def check_size(setup: Setup, compiled: bool) -> None:
    """Refuse a run that cannot end in reasonable time or memory (see module docstring)."""
    sim, sens = setup.config.simulation, setup.blocks.sensor
    n_steps = sim.n_steps
    if sens.delay > n_steps:
        raise ConfigError(
            f"[sensing -> delay] {sens.delay} samples is longer than the run ({n_steps} sample "
            "periods): the controller would never see a measurement"
        )
    steps = (n_steps + 1) * sim.substeps
    scale = max(1.0, setup.n / 2) ** 2 if compiled else 1.0  # see STEP_COST_MEASURED
    est = steps * _STEP_COST[0 if compiled else 1] * scale
    if est > MAX_SECONDS:
        raise ConfigError(
            f"[simulation] {n_steps + 1:.3g} samples x {sim.substeps} substeps = {steps:.3g} "
            f"plant steps: at least {est / 3600:.3g} h on this engine (limit "
            f"{MAX_SECONDS / 3600:g} h); shorten duration, raise dt or lower substeps"
        )


def _state(setup: Setup, n_state: int, work: int, mt: int) -> driver.LoopState:
    n = setup.n
    d = setup.blocks.sensor.delay
    return driver.LoopState(
        setup.initial.q0.astype(float).copy(), setup.initial.dq0.astype(float).copy(), np.zeros(n),
        np.zeros(n), np.zeros(n), np.zeros(n_state), np.zeros(n), np.zeros((d + 1, n)),
        np.zeros(max(work, 1)), np.full(n, np.nan), np.zeros(n), np.zeros(n), np.zeros(2),
        np.zeros(mt), np.zeros(mt), np.zeros(4, dtype=np.int64), np.full(n, np.nan),
    )  # fmt: skip


def assemble(setup: Setup, compiled: bool = True) -> tuple[Any, Any, Any, driver.LoopState, Any]:
    """The driver's arguments for ``setup``: kernels ``K``, parameters ``P``, scratch ``S``,
    the initial loop state ``X`` and ``obs``, the observer (for :func:`run_setup` and the
    sampled-loop linearisation of :mod:`robotfb.sim.linearize`); ``compiled`` False: the
    controller's kernels interpreted (the generic Python loop)."""
    cfg = setup.config
    sim, st_cfg = cfg.simulation, cfg.stop
    n, dt, n_steps = setup.n, sim.dt, sim.n_steps
    mt = task_dim(setup.blocks.model)
    every = driver.record_every(n_steps, sim.record_every)
    obs = setup.blocks.observer
    famM, PM, WM = _family(setup.blocks.model)
    if setup.blocks.plant is setup.blocks.model:
        famP, PP, WP = famM, PM, WM
    else:
        famP, PP, WP = _family(setup.blocks.plant)
        if famP is famM and type(PP) is type(PM) and type(WP) is type(WM):
            WP = WM  # one scratch: a family may reuse terms of the reading in the plant step
    okern = obs.kernels if has_kernels(obs) else _python_observer(obs)
    OP = obs.params
    sens = setup.blocks.sensor
    # an ideal reading is q itself: no fresh sensor (and noise generator) to make for it
    q_first = setup.initial.q0 if sens.ideal else sens.fresh().read(setup.initial.q0)
    st0 = np.ascontiguousarray(obs.init(q_first, setup.initial.qh0, setup.initial.y0), dtype=float)
    inputs = obs.inputs
    lim = setup.blocks.torque_limit
    L = driver.LoopParams(
        n_steps, dt, dt / sim.substeps, sim.substeps, integrators.INTEGRATORS[sim.integrator],
        every, float(st_cfg.state_bound), float(st_cfg.max_condition),
        float(setup.blocks.gains.alpha), lim is not None, not sens.ideal,
        "true_velocity" in inputs, "model_acceleration" in inputs, online.TRANSIENT,
        setup.blocks.actuator is not None,
    )  # fmt: skip
    ctrl = setup.blocks.controller
    ckern = ctrl.kernels if compiled else python_kernels(ctrl.kernels)
    K = driver.Kernels(famM, famP, okern, ckern)
    P = driver.Params(
        L, PM, PP, OP, sens.params, np.ascontiguousarray(setup.blocks.gains.Kc, dtype=float),
        np.full(n, np.inf) if lim is None else np.asarray(lim, float),
        setup.blocks.actuator or actuator.actuator_params(0.0, None, n, L.h), ctrl.params,
    )  # fmt: skip
    S = driver.Scratch(WM, WP, integrators.integrator_work(n), ctrl.work())
    X = _state(setup, st0.size, int(obs.work_size), mt)
    X.st[:] = st0
    return K, P, S, X, obs


_WARM: set[Any] = set()


class _Untyped(Exception):
    """An argument whose numba type :func:`_struct` does not derive from its structure."""


def _struct(v: Any) -> Any:
    """A hashable key that determines numba's type of the argument ``v`` (what
    ``numba.typeof(v, Purpose.argument)`` looks at, nothing else): a tuple's class and its
    elements' keys; an array's dtype, rank, layout flags, writeability and alignment; the
    type of a scalar; a kernel by identity; a bound kernel by its numba type. Anything
    else raises :class:`_Untyped` (such calls go through numba's dispatcher)."""
    t = type(v)
    if t is np.ndarray:
        f = v.flags
        return (v.dtype, v.ndim, f.c_contiguous, f.f_contiguous, f.writeable, f.aligned)
    if t is float or t is bool or t is np.float64 or t is np.int64 or t is np.bool_:
        return t
    if t is int:
        if -(2**63) <= v < 2**63:  # numba types such an int as int64 (larger: uint64)
            return t
        raise _Untyped
    if isinstance(v, tuple) and (t is tuple or hasattr(t, "_fields")):
        return (t, *(_struct(x) for x in v))
    nt = getattr(v, "numba_type", None)
    if nt is not None and not hasattr(v, "py_func"):  # Bound, Unbound, Packed
        return ("nt", nt)
    if hasattr(v, "py_func") and hasattr(v, "overloads"):  # a numba kernel
        return ("fn", v)
    raise _Untyped


#: compiled entry points of the driver by the structure of its arguments (:func:`_struct`)
_ENTRY: dict[Any, Any] = {}


#: the structure of long-lived kernel sets (the families' and observers' records of kernels)
#: by identity; each entry holds its object, so that its id is not reused
_KSTRUCT: dict[int, tuple[Any, Any]] = {}


def _kernels_struct(K: Any) -> Any:
    """:func:`_struct` of the driver's kernel sets ``K``, each set's computed once."""
    parts = []
    for f in K:
        hit = _KSTRUCT.get(id(f))
        if hit is None or hit[0] is not f:
            if len(_KSTRUCT) >= 256:  # sets made per run (bound kernels): bounded
                _KSTRUCT.clear()
            hit = _KSTRUCT[id(f)] = (f, _struct(f))
        parts.append(hit[1])
    return (type(K), *parts)


def _entry(chunk: Any, head: Any, T: Any, k_end: int) -> Any:
    """The compiled entry point of the driver ``chunk`` for arguments whose leading part has
    the structure ``head`` and whose chunk is ``T``, or ``chunk`` itself (numba's dispatcher,
    or whatever stands in for it) when not known yet. Calling the entry point runs the same
    machine code as the dispatcher; it only skips the dispatcher's typing of the arguments
    (about 0.3 ms per call for the driver's nested records, paid per chunk:
    benchmarks/profile_sweep.py)."""
    if head is None:
        return chunk
    try:
        key = (chunk, head, _struct(T), _struct(k_end))
    except _Untyped:
        return chunk
    return _ENTRY.get(key, chunk)


def _learn(chunk: Any, head: Any, args: tuple[Any, ...]) -> None:
    """Record the entry point the dispatcher chose for ``args`` (after a call with them)."""
    from numba.core.typing.typeof import Purpose, typeof

    overloads = getattr(chunk, "overloads", None)  # None: not numba's dispatcher (a wrapper)
    if head is None or overloads is None:
        return
    try:
        key = (chunk, head, _struct(args[-2]), _struct(args[-1]))
        sig = tuple(typeof(a, Purpose.argument) for a in args)
    except (_Untyped, ValueError):
        return
    cres = overloads.get(sig)
    if cres is not None:
        _ENTRY[key] = cres.entry_point


def run_setup(
    setup: Setup,
    *,
    compiled: bool,
    grid: tuple[Array, Array, Array] | None = None,
    progress: Any = None,
    bind: bool | None = None,
) -> SimResult:
    """Run ``setup`` on the compiled driver or the generic Python loop.

    ``grid`` is the trajectory on the whole sample grid when already computed (batches share
    it); otherwise it is evaluated chunk by chunk. ``bind``: the compiled run on bound
    kernels (:data:`BIND_MODE`; None: bound only with ``ROBOTFB_BIND_KERNELS=1``). Ctrl-C
    stops the run between chunks (about 0.2 s) with ``stop_cause = "interrupted at t =
    ..."``.
    """
    check_size(setup, compiled)
    cfg = setup.config
    sim = cfg.simulation
    n, dt, n_steps = setup.n, sim.dt, sim.n_steps
    mt = task_dim(setup.blocks.model)
    every = driver.record_every(n_steps, sim.record_every)
    K, P, S, X, obs = assemble(setup, compiled)
    st0 = X.st.copy()
    sens = setup.blocks.sensor
    O = online.online(n)
    m = n_steps // every + 1
    R = driver.Records(
        np.empty(m), np.empty(m, dtype=np.int64), *(np.empty((m, n)) for _ in range(4)),
        *(np.empty((m, mt)) for _ in range(3)), np.empty((m, n)), np.empty(m),
    )  # fmt: skip
    chunk = driver.run_chunk if compiled else driver.python_chunk()
    head = None  # the structure of the arguments but the chunk's (compiled runs: _entry)
    # the driver's noise stream: Sensor.draws from the seed (zeros without noise: no fresh
    # generator needed, Sensor.draws does not touch it)
    noise = sens.fresh() if sens.noise_std else sens
    load = None
    helped = bound = False
    if compiled:
        t0 = time.perf_counter()
        recs = tuple(type(x) for x in (P.model, P.plant, P.observer, P.controller))
        bound = BIND_KERNELS if bind is None or BIND_MODE != "auto" else bool(bind)
        if bound:  # each kernel compiled (or loaded) once per signature
            K, P = driver.bind(K, P, S, X)
        key = (*recs, *(getattr(k, "numba_type", k) for f in K for k in f))
        if key not in _WARM:  # compile or load the driver from the cache before timing
            XW = _state(setup, st0.size, int(obs.work_size), mt)
            XW.cnt[0] = 0
            TW = driver.Chunk(*(np.zeros((1, mt)) for _ in range(3)), np.zeros((1, n)))
            # a new inlined driver: a helper process may compile some kernels alongside (bound,
            # the kernels were compiled by bind, before)
            js = None if bound else (lambda: precompile.jobs(K, P, S, XW))
            with precompile.Helper(js) as helper:
                chunk(K, P, S, XW, online.online(n), R, TW, 0)
            helped = helper.started
            _WARM.add(key)
            load = time.perf_counter() - t0
        try:
            head = (_kernels_struct(K), _struct((P, S, X, O, R)))
        except _Untyped:
            head = None
    wall = 0.0
    rate: float | None = None
    interrupted = None
    if progress is not None:
        progress(0.0)
    try:  # Ctrl-C anywhere in the loop (in a chunk or between two) keeps the series so far
        while X.cnt[0] <= n_steps:
            k0 = int(X.cnt[0])
            rows = driver.chunk_rows(rate, n_steps + 1 - k0)
            if grid is not None:
                T = driver.Chunk(*(g[k0 : k0 + rows] for g in grid), noise.draws(rows))
            else:
                ts = np.arange(k0, k0 + rows) * dt
                xd = setup.blocks.trajectory.derivatives(ts, 2)
                T = driver.Chunk(*(np.ascontiguousarray(a.T) for a in xd), noise.draws(rows))
            call = _entry(chunk, head, T, k0 + rows)
            w0 = time.perf_counter()
            call(K, P, S, X, O, R, T, k0 + rows)
            dw = time.perf_counter() - w0
            if call is chunk and head is not None:
                _learn(chunk, head, (K, P, S, X, O, R, T, k0 + rows))
            wall += dw
            rate = rows / max(dw, 1e-9)
            if progress is not None:
                progress(min(int(X.cnt[0]), n_steps) / max(n_steps, 1))
    except KeyboardInterrupt:
        interrupted = max(int(X.cnt[0]) - 1, 0) * dt
    code, stop_k, j = int(X.cnt[2]), int(X.cnt[3]), int(X.cnt[1])
    cause, stop_time = None, None
    if interrupted is not None:
        cause, stop_time = f"interrupted at t = {interrupted:.6g} s", interrupted
    elif code != stop.OK:
        cause = stop_cause(
            stop.RULES[code], setup, q=X.q, v=X.v, tau=X.tau, value=X.info[0],
            sigma_min=X.info[1],
        )  # fmt: skip
        stop_time = stop_k * dt
    t, _, Q, DQ, QH, DQH, Xs, XDR, E, TAU, E2 = (a if j == a.shape[0] else a[:j].copy() for a in R)
    settings = setup.settings()
    report = getattr(setup.blocks.plant, "run_report", None)  # plant effects: stop events
    if report is not None:
        settings.update(report(S.plant))
    settings["engine"] = "fast (compiled)" if compiled else "reference (Python loop)"
    if every != sim.record_every:
        settings["record_every (raised to keep at most "
                 f"{driver.MAX_RECORDED} rows)"] = every  # fmt: skip
    if bound:
        settings["fast path driver"] = "bound kernels (one driver for the observers of a batch)"
    if load is not None:
        settings["fast path compile/load in this process [s]"] = round(load, 3)
        if helped:
            settings["fast path compile"] = "with a helper process (robotfb.sim.precompile)"
    return SimResult(
        t=t, q=Q, dq=DQ, qh=QH, dqh=DQH, x=Xs, xd=XDR, e=E, tau=TAU, settings=settings,
        completed=cause is None, stop_time=stop_time, stop_cause=cause, wall_time=wall,
        online=online.values(O),
        e2_cumulative=E2, k_recorded=R.K[:j].copy(), dt=dt, config=config_data(cfg),
    )  # fmt: skip


def _fmt_vec(name: str, v: np.ndarray, unit: str) -> str:
    i = int(np.argmax(np.abs(v)))
    return f"{name}{i + 1} = {v[i]:.4g} {unit}"


def stop_cause(
    rule: str,
    setup: Setup,
    *,
    q: Array | None = None,
    v: Array | None = None,
    tau: Array | None = None,
    value: float = 0.0,
    sigma_min: float = 0.0,
) -> str:
    """The message of a stop rule, the same for both loops.

    ``rule`` is ``singular`` (``value`` = cond(J)), ``tau``, ``plant``, ``mass``, ``observer``,
    ``dq``, ``q`` or ``observer_bound`` (``value`` = the largest observer state).
    """
    stop, obs = setup.config.stop, setup.blocks.observer.name
    bound = f"state beyond bound {stop.state_bound:g}"
    if rule == "singular":
        return (
            f"Jacobian near singular: cond(J) = {value:.3g} > {stop.max_condition:.3g} "
            f"(smallest singular value {sigma_min:.3g})"
        )
    if rule == "tau":
        return f"non-finite torque ({_fmt_vec('tau', tau, 'N m')})"  # type: ignore[arg-type]
    if rule == "plant":
        return "non-finite plant state (q or q')"
    if rule == "mass":
        return (
            "the plant's forward dynamics failed: its mass matrix M(q) is not positive "
            f"definite ({_fmt_vec('q', q, 'rad')})"  # type: ignore[arg-type]
        )
    if rule == "observer":
        return f"non-finite {obs} observer state"
    if rule == "dq":
        return f"{bound}: {_fmt_vec('dq', v, 'rad/s')}"  # type: ignore[arg-type]
    if rule == "q":
        return f"{bound}: {_fmt_vec('q', q, 'rad')}"  # type: ignore[arg-type]
    return f"{obs} observer {bound} (max {value:.3g})"


def reference_grid(setup: Setup, n_steps: int) -> tuple[Array, Array, Array]:
    """``xd, xd', xd''`` at every sample ``k dt``, k = 0..n_steps, as (n_steps + 1, m) arrays."""
    ts = np.arange(n_steps + 1) * setup.config.simulation.dt
    xd, xd1, xd2 = setup.blocks.trajectory.derivatives(ts, 2)
    return (np.ascontiguousarray(xd.T), np.ascontiguousarray(xd1.T), np.ascontiguousarray(xd2.T))
