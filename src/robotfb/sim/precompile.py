"""Compile part of a new driver's kernels in a second process, on a machine with a spare core.

The first run of a new combination of blocks compiles the driver of :mod:`robotfb.sim.driver`
(numba, one core, 10-15 s for a URDF arm) and keeps it in numba's on-disk cache. The driver's
kernels compile one after another as numba's type inference reaches them, but several of them
do not depend on each other: the plant's forward dynamics and the controller's bias, Jdot w and
M, the observer's step. When the first warm-up call of the driver has not returned within
:data:`AFTER` seconds (so the driver was not in the cache, which loads in about 0.04 s), a
helper process compiles those kernels, for the argument types the driver will pass them, into
the same on-disk cache; when this process's compilation reaches one of them, numba finds it in
the cache and loads it instead of compiling it. The helper is stopped as soon as the warm-up
returns.

Nothing depends on the helper for correctness: a kernel it has not finished is compiled here as
it would be without it, and the compiled code is the same. It runs only when the machine has
more than one CPU, not in a pool's worker process, not in a frozen or embedded application
(whose ``sys.executable`` is not a Python interpreter), and ``ROBOTFB_PRECOMPILE=0`` turns it
off; anything that keeps it from starting (a block's records that pickle cannot send, no
interpreter) only means this process compiles everything, as without it. The helper compiles
from the sources this process compiled from: it receives their digests (see
:data:`robotfb.kernel_sources.SOURCES`) and compiles nothing when a file changed since (its
entries, keyed by those sources, would not be this process's). It is stopped (SIGTERM) when
the warm-up returns or is interrupted; a parent killed outright leaves it to finish its few
kernels and exit. Measured on this project's 2-core machine, the first UR5 run's compilation:
see the README.

Run as ``python -m robotfb.sim.precompile``: reads a pickled ``{"sources": {path: digest},
"jobs": [(module, qualified name, numba signature), ...]}`` from stdin and compiles each kernel
for its signature.
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import threading
from collections.abc import Iterable
from typing import Any

#: start the helper when the warm-up call has not returned after this long, s
AFTER = 0.25


def jobs(K: Any, P: Any, S: Any, X: Any) -> list[tuple[Any, tuple[Any, ...]]]:
    """The driver's kernels the helper compiles, each with arguments of the types the driver
    passes (:func:`robotfb.sim.driver.run_chunk`), in the reverse of the order in which the
    driver's compilation reaches them, so that the two processes meet in the middle: the
    integrator's ``base`` (reached last), the controller's ``torque`` (with the model's
    ``jdot_w``, ``mass``, ``bias``, ``friction`` and ``solve`` it calls), the observer's step,
    the plant's forward dynamics, then the model's kernels one by one (already compiled when
    the controller's torque is). The controller's ``context`` and the kernels it calls are
    reached first by the driver and left to it."""
    from robotfb.kernels import ObserverInput

    C = S.control
    inp = ObserverInput(X.qm, C.w, X.tau, X.nan, X.nan)
    row = X.xt  # a row of the chunk's trajectory (T.XD1[r]): 1-d, contiguous, m floats
    ctl = (K.model, P.model, S.model, P.controller, row, row, X.qm, X.qh, X.qhd, C, X.tau)
    out = [
        (K.plant.base, (P.plant, S.plant, X.q)),
        (K.controller.torque, ctl),
        (K.observer.step, (P.observer, X.st, inp, X.qh, X.qhd, X.owork)),
        (K.plant.accel, (P.plant, S.plant, X.q, X.zero, X.v, X.tau, X.acc)),
        (K.model.bias, (P.model, S.model, X.qhd, C.w, C.cw)),
        (K.model.jdot_w, (P.model, S.model, X.qhd, C.w, C.jd)),
        (K.model.mass, (P.model, S.model, C.M)),
        (K.model.friction, (P.model, X.qhd, C.fq)),
    ]
    if K.model.accel is not K.plant.accel or type(P.model) is not type(P.plant):
        out.insert(4, (K.model.accel, (P.model, S.model, X.qm, X.zero, X.v, X.tau, X.acc)))
    return out


def _signatures(js: Iterable[tuple[Any, tuple[Any, ...]]]) -> list[tuple[str, str, Any]]:
    from numba import typeof

    out, seen = [], set()
    for disp, args in js:
        py = getattr(disp, "py_func", None)
        if py is None:  # not a numba kernel
            continue
        sig = tuple(typeof(a) for a in args)
        key = (py.__module__, py.__qualname__, sig)
        if key not in seen:
            seen.add(key)
            out.append(key)
    return out


def _interpreter() -> bool:
    """``sys.executable`` is a Python interpreter (not a frozen or embedding application)."""
    exe = sys.executable
    if not exe or getattr(sys, "frozen", False):
        return False
    return os.path.basename(exe).lower().startswith("python")


def enabled() -> bool:
    """The helper may run: more than one CPU, not in a worker process of a pool (a sweep's
    workers already use the cores), and not turned off by ``ROBOTFB_PRECOMPILE=0``."""
    if os.environ.get("ROBOTFB_PRECOMPILE", "1").strip().lower() in ("0", "false", "no", "off"):
        return False
    import multiprocessing

    if multiprocessing.parent_process() is not None:
        return False
    return cpus() > 1


def cpus() -> int:
    """The CPUs this process may run on (its affinity; the CPU count where there is none)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not on Linux
        return os.cpu_count() or 1


class Helper:
    """Starts the helper process :data:`AFTER` seconds after entering unless :meth:`stop`
    came first; :meth:`stop` (and leaving) ends it. Use as a context manager around the
    warm-up call.

    ``js``: the kernels and arguments (:func:`jobs`), or a callable returning them (evaluated
    here, so that a block whose arguments cannot be described only means no helper). When
    :func:`enabled` is false nothing is evaluated and the helper never starts."""

    def __init__(self, js: Any) -> None:
        from robotfb import kernel_sources

        try:
            if js is None or not enabled():
                raise LookupError("the helper is off")
            if callable(js):
                js = js()
            payload = {"sources": dict(kernel_sources.SOURCES), "jobs": _signatures(js)}
            self._payload: bytes | None = pickle.dumps(payload)
        except Exception:  # off, or e.g. a record pickle cannot send (a class made in a function)
            self._payload = None
        self._proc: subprocess.Popen[bytes] | None = None
        self._lock = threading.Lock()
        self._stopped = False
        self._timer = threading.Timer(AFTER, self._start)
        self._timer.daemon = True
        #: whether the helper was started (for the tests and the settings)
        self.started = False

    def _start(self) -> None:
        with self._lock:
            if self._stopped or self._payload is None or not _interpreter():
                return
            proc = None
            try:  # (a thread: nothing may escape it, not even a traceback on stderr)
                env = dict(os.environ)
                env["PYTHONPATH"] = os.pathsep.join(str(p) for p in sys.path if p)
                proc = subprocess.Popen(
                    # -P: not the working directory first (a robotfb/ there would shadow ours)
                    [sys.executable, "-P", "-m", "robotfb.sim.precompile"],
                    stdin=subprocess.PIPE,
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL,
                    env=env,
                )
                assert proc.stdin is not None
                proc.stdin.write(self._payload)
                proc.stdin.close()
            except Exception:  # no helper: this process compiles everything, as without it
                if proc is not None:
                    proc.kill()
                    proc.wait()
                return
            self._proc = proc
            self.started = True

    def __enter__(self) -> Helper:
        self._timer.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def stop(self) -> None:
        """Cancel the start, or end the running helper (numba writes each cache file to a
        temporary name and renames it, so a stopped helper leaves no partial entry)."""
        with self._lock:
            self._stopped = True
            self._timer.cancel()
            proc = self._proc
        if proc is not None and proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def main() -> None:
    """The helper: compile each job read from stdin (see the module docstring)."""
    import importlib

    from robotfb import kernel_sources

    try:
        work = pickle.loads(sys.stdin.buffer.read())
    except Exception:  # a class the parent could pickle but this process cannot import
        return
    if kernel_sources.changed(work["sources"]):  # edited since the parent compiled: not ours
        return
    for module, qualname, sig in work["jobs"]:
        try:
            obj: Any = importlib.import_module(module)
            for part in qualname.split("."):
                obj = getattr(obj, part)
            obj.compile(sig)
        except Exception:  # best effort: the parent compiles what is missing
            continue


if __name__ == "__main__":
    main()
