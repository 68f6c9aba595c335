"""Linearisation of the sampled closed loop that is run: the Jacobian of the one-sample map and
the state-transition (monodromy) matrix along a run.

The loop of :mod:`robotfb.sim.driver` maps the state at sample k to the state at sample k + 1,
``s_{k+1} = F_k(s_k)`` with ``s = [q; q'; tau; st]``: the plant's joint position and velocity,
the torque held over the previous sample (observers may read it) and the observer's state. One
sample is the driver's own :func:`~robotfb.sim.driver.run_chunk` for that sample (reading,
observer, torque (37), saturation, ``substeps`` plant steps with the torque held): nothing of
the loop is written a second time. The Jacobian ``A_k = dF_k/ds`` is formed column by column
by central differences of that compiled step (:data:`REL_STEP`; checked against complex-step
derivatives, which carry no truncation error, in ``tests/test_linearize.py``), and the
transition matrix over samples ``k0 .. k1 - 1`` is ``Phi = A_{k1-1} ... A_{k0}``, accumulated
with a running scale (``log_scale``) so that neither overflows.

The sensor is linearised without noise and quantization (both are not differentiable; their
effect is not part of local stability); a measurement delay is refused.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from robotfb.errors import ConfigError
from robotfb.kernels import kernel
from robotfb.sim import driver, engine, online, stop
from robotfb.sim.build import Setup, task_dim
from robotfb.sim.sensing import SensorParams

#: central-difference step of state component j: ``REL_STEP (1 + |s_j|)`` (unit of s_j); small
#: enough not to straddle the implicit Sgn's kink of the paper's observer on its orbit (|qt|
#: within dt^2 Ko3 ~ 5e-6 rad at 1 ms), large against rounding (relative error ~1e-7)
REL_STEP = 1e-8
#: samples per call of the compiled transition kernel (so Ctrl-C and progress get control)
CHUNK = 20_000
#: stop code offset: a perturbed step (not the nominal one) hit a stop rule
PERTURBED = 100


@kernel(_nrt=True)
def pack(X, s):
    """``s = [q; q'; tau; st]`` of the loop state ``X``."""
    n = X.q.size
    for i in range(n):
        s[i], s[n + i], s[2 * n + i] = X.q[i], X.v[i], X.tau[i]
    for i in range(X.st.size):
        s[3 * n + i] = X.st[i]


@kernel(_nrt=True)
def unpack(s, X):
    """The loop state ``X`` from ``s`` (the inverse of :func:`pack`)."""
    n = X.q.size
    for i in range(n):
        X.q[i], X.v[i], X.tau[i] = s[i], s[n + i], s[2 * n + i]
    for i in range(X.st.size):
        X.st[i] = s[3 * n + i]


@kernel(_nrt=True)
def _copy(X, Y):
    Y.q[:] = X.q
    Y.v[:] = X.v
    Y.tau[:] = X.tau
    Y.qh[:] = X.qh
    Y.qhd[:] = X.qhd
    Y.st[:] = X.st
    Y.qm[:] = X.qm
    Y.acc[:] = X.acc
    Y.owork[:] = X.owork
    Y.cnt[:] = X.cnt


@kernel(_nrt=True)
def advance(K, P, S, X, O, R, T, k_end):
    """The nominal loop from sample ``X.cnt[0]`` to ``k_end`` (no Jacobians); stop code."""
    X.cnt[1] = 0
    return driver.run_chunk(K, P, S, X, O, R, T, k_end)


@kernel(_nrt=True)
def transition(K, P, S, X, Y, O, R, T, k_end, Phi, work, log_scale):
    """Samples ``X.cnt[0] .. k_end - 1``: ``Phi <- A_k Phi`` at each (module docstring), then
    the nominal step. ``work`` is (4 + N, N) scratch (rows 0-3: s, s+, s-, steps; then A_k);
    ``log_scale[0]`` collects the logarithm of the factors taken out of Phi. Returns the stop
    code of the nominal step, or :data:`PERTURBED` + the code of a perturbed one."""
    N = Phi.shape[0]
    k0 = X.cnt[0]
    s, sp, sm, h = work[0], work[1], work[2], work[3]
    A = work[4:]
    tmp = np.empty(N)
    for k in range(k0, k_end):
        r = k - k0
        Tk = driver.Chunk(T.XD[r:], T.XD1[r:], T.XD2[r:], T.noise[r:])
        pack(X, s)
        for j in range(N):
            h[j] = REL_STEP * (1.0 + abs(s[j]))
        for j in range(N):
            for side in range(2):
                _copy(X, Y)
                sj = s[j]
                s[j] = sj + h[j] if side == 0 else sj - h[j]
                unpack(s, Y)
                s[j] = sj
                Y.cnt[1] = 0
                code = driver.run_chunk(K, P, S, Y, O, R, Tk, k + 1)
                if code != stop.OK:
                    X.cnt[2], X.cnt[3] = code, k
                    return PERTURBED + code
                pack(Y, sp if side == 0 else sm)
            for i in range(N):
                A[i, j] = (sp[i] - sm[i]) / (2.0 * h[j])
        X.cnt[1] = 0
        code = driver.run_chunk(K, P, S, X, O, R, Tk, k + 1)
        if code != stop.OK:
            return code
        big = 0.0
        for c in range(N):
            for i in range(N):
                acc = 0.0
                for m in range(N):
                    acc += A[i, m] * Phi[m, c]
                tmp[i] = acc
            for i in range(N):
                Phi[i, c] = tmp[i]
                big = max(big, abs(tmp[i]))
        if big > 1e100 or (0.0 < big < 1e-100):
            for c in range(N):
                for i in range(N):
                    Phi[i, c] /= big
            log_scale[0] += math.log(big)
    return stop.OK


@dataclass
class Loop:
    """The compiled driver's arguments for a linearisation (:func:`loop_of`), and its state
    size ``N``."""

    setup: Setup
    K: Any
    P: Any
    S: Any
    X: Any
    Y: Any
    O: Any
    R: Any
    N: int

    @property
    def dt(self) -> float:
        """The sample period, s."""
        return float(self.P.loop.dt)


def loop_of(setup: Setup) -> Loop:
    """The loop of ``setup`` ready to be linearised (sensor without noise and quantization).

    Raises
    ------
    robotfb.errors.ConfigError
        For a measurement delay, or a block without compiled kernels.
    """
    sens = setup.blocks.sensor
    if sens.delay:
        raise ConfigError(
            f"[sensing -> delay] {sens.delay} samples: the sampled-loop linearisation needs "
            "delay = 0 (the delay line would be part of the state)"
        )
    why = engine.unsupported(setup)
    if why is not None:
        raise ConfigError(f"the sampled-loop linearisation runs the compiled driver: {why}")
    K, P, S, X, _ = engine.assemble(setup)
    big = 1 << 62
    L = P.loop._replace(n_steps=big, every=big, truth=False)
    P = P._replace(loop=L, sensor=SensorParams(0.0, 0, False))
    n, mt = setup.n, task_dim(setup.blocks.model)
    Y = engine._state(setup, X.st.size, X.owork.size, mt)
    R = driver.Records(
        np.empty(1), np.empty(1, dtype=np.int64), *(np.empty((1, n)) for _ in range(4)),
        *(np.empty((1, mt)) for _ in range(3)), np.empty((1, n)), np.empty(1),
    )  # fmt: skip
    X.cnt[0] = 0
    return Loop(setup, K, P, S, X, Y, online.online(n), R, 3 * n + X.st.size)


def _chunk(loop: Loop, k0: int, rows: int) -> driver.Chunk:
    ts = np.arange(k0, k0 + rows) * loop.dt
    xd = loop.setup.blocks.trajectory.derivatives(ts, 2)
    return driver.Chunk(*(np.ascontiguousarray(a.T) for a in xd), np.zeros((rows, loop.setup.n)))


def run_to(loop: Loop, k_end: int) -> int:
    """Advance the nominal loop to sample ``k_end``; the stop code (``stop.OK``)."""
    while loop.X.cnt[0] < k_end:
        k0 = int(loop.X.cnt[0])
        rows = min(driver.MAX_CHUNK, k_end - k0)
        code = advance(loop.K, loop.P, loop.S, loop.X, loop.O, loop.R, _chunk(loop, k0, rows),
                       k0 + rows)  # fmt: skip
        if code != stop.OK:
            return int(code)
    return stop.OK


def state(loop: Loop) -> np.ndarray:
    """The current ``s = [q; q'; tau; st]``."""
    s = np.empty(loop.N)
    pack(loop.X, s)
    return s


@dataclass
class Transition:
    """``Phi`` (scaled by ``exp(log_scale)``) over samples ``k0 .. k_end - 1``; ``code`` is
    the stop code (``stop.OK``: the whole window ran; otherwise ``k_end`` is where it ended)."""

    Phi: np.ndarray
    log_scale: float
    k0: int
    k_end: int
    code: int

    def log_rho(self) -> float:
        """Natural logarithm of the spectral radius of the transition matrix (-inf if 0)."""
        mu = np.abs(np.linalg.eigvals(self.Phi))
        top = float(mu.max()) if mu.size else 0.0
        return math.log(top) + self.log_scale if top > 0 else -math.inf

    def multipliers(self, count: int = 4) -> list[float]:
        """The ``count`` largest |eigenvalues| as log10 (the multipliers can overflow a float)."""
        mu = np.sort(np.abs(np.linalg.eigvals(self.Phi)))[::-1][:count]
        return [
            (math.log(float(m)) + self.log_scale) / math.log(10) if m > 0 else -math.inf for m in mu
        ]


def transition_over(loop: Loop, samples: int, progress: Any = None) -> Transition:
    """The transition matrix of the next ``samples`` samples from the loop's current state."""
    N = loop.N
    Phi = np.eye(N)
    work = np.zeros((4 + N, N))
    log_scale = np.zeros(1)
    k0 = int(loop.X.cnt[0])
    k_end = k0 + samples
    code = stop.OK
    while loop.X.cnt[0] < k_end:
        k = int(loop.X.cnt[0])
        rows = min(CHUNK, k_end - k)
        code = int(transition(loop.K, loop.P, loop.S, loop.X, loop.Y, loop.O, loop.R,
                              _chunk(loop, k, rows), k + rows, Phi, work, log_scale))  # fmt: skip
        if progress is not None:
            progress((int(loop.X.cnt[0]) - k0) / max(samples, 1))
        if code != stop.OK:
            break
    end = int(loop.X.cnt[0]) if code == stop.OK else int(loop.X.cnt[3])
    return Transition(Phi, float(log_scale[0]), k0, end, code)
