"""The Jacobian of the sampled loop's one-sample map (robotfb.sim.linearize) against complex-step
derivatives of the same step (no truncation error: Squire & Trapp, SIAM Rev. 40, 1998), taken
through the kernels' Python functions with complex state, and the transition matrix against
the product of single-step Jacobians."""

from __future__ import annotations

import math
import types

import numpy as np
import pytest
from numba.core.registry import CPUDispatcher

from robotfb.errors import ConfigError
from robotfb.sim import driver, stop
from robotfb.sim import linearize as lz
from robotfb.sim.build import as_setup

H = 1e-30  # complex step


class _CMath:
    """``math`` for complex-step arguments: numpy's functions (complex in, complex out)."""

    pi, inf, nan, e = math.pi, math.inf, math.nan, math.e
    cos, sin, sqrt, exp, log, tan = np.cos, np.sin, np.sqrt, np.exp, np.log, np.tan

    @staticmethod
    def isfinite(x):
        return math.isfinite(complex(x).real)

    @staticmethod
    def atan2(y, x):
        y, x = complex(y), complex(x)
        re = math.atan2(y.real, x.real)
        im = (x.real * y.imag - y.real * x.imag) / (x.real**2 + y.real**2)
        return np.complex128(complex(re, im))


def _abs(x):
    return x if complex(x).real >= 0 else -x


def _py(f, memo):
    """``f`` (a kernel) as its Python function, with every kernel it calls converted too and
    ``math``/``abs`` replaced by complex-step versions."""
    if not isinstance(f, CPUDispatcher):
        return f
    if f in memo:
        return memo[f]
    pf = f.py_func
    g = dict(pf.__globals__)
    new = types.FunctionType(pf.__code__, g, pf.__name__, pf.__defaults__, pf.__closure__)
    memo[f] = new
    for k, v in list(g.items()):
        if isinstance(v, CPUDispatcher):
            g[k] = _py(v, memo)
    g["math"], g["abs"] = _CMath, _abs
    return new


def _complex(x):
    if isinstance(x, np.ndarray):
        return x.astype(complex) if x.dtype.kind == "f" else x.copy()
    if isinstance(x, tuple) and hasattr(x, "_fields"):
        return type(x)(*(_complex(v) for v in x))
    return x


def _kernels(K, memo):
    return type(K)(*(type(f)(*(_py(k, memo) for k in f)) for f in K))


def complex_step_jacobian(loop: lz.Loop) -> np.ndarray:
    """``A_k`` at the loop's current state by complex steps through the Python kernels."""
    memo: dict = {}
    chunk = _py(driver.run_chunk, memo)
    K = _kernels(loop.K, memo)
    pack, unpack = lz.pack.py_func, lz.unpack.py_func
    k = int(loop.X.cnt[0])
    T = lz._chunk(loop, k, 1)
    s0 = np.empty(loop.N)
    lz.pack(loop.X, s0)
    A = np.empty((loop.N, loop.N))
    for j in range(loop.N):
        X, S, O, R = (_complex(a) for a in (loop.X, loop.S, loop.O, loop.R))
        s = s0.astype(complex)
        s[j] += 1j * H
        unpack(s, X)
        X.cnt[1] = 0
        with np.errstate(all="ignore"):
            code = chunk(K, loop.P, S, X, O, R, T, k + 1)
        assert code == stop.OK
        out = np.empty(loop.N, complex)
        pack(X, out)
        A[:, j] = out.imag / H
    return A


@pytest.fixture(scope="module")
def paper_loop():
    setup = as_setup("examples/paper.toml")
    loop = lz.loop_of(setup)
    assert lz.run_to(loop, 500) == stop.OK
    return loop


def step_jacobian(loop: lz.Loop) -> np.ndarray:
    """``A_k``, the Jacobian of the next sample's map from :func:`lz.transition_over` over one
    sample (the loop advances by that sample)."""
    tr = lz.transition_over(loop, 1)
    assert tr.code == stop.OK
    return tr.Phi * math.exp(tr.log_scale)


def _check_against_complex_step(loop):
    ref = complex_step_jacobian(loop)
    A = step_jacobian(loop)
    scale = np.abs(ref).max(axis=0) + 1e-12  # per column (states have different units)
    err = np.abs(A - ref) / scale
    assert err.max() < 1e-5, err.max()
    return ref


def test_step_jacobian_matches_complex_step_paper(paper_loop):
    ref = _check_against_complex_step(paper_loop)
    n = 2
    # an independent entry: q_{k+1} depends on q'_k by dt (to first order, RK4 with a held torque)
    assert ref[0, n] == pytest.approx(1e-3, rel=1e-2)


def test_step_jacobian_matches_complex_step_with_another_observer_and_euler():
    setup = as_setup(
        {
            "observer": {"name": "model-free", "discretization": "zoh"},
            "simulation": {"dt": 0.002, "duration": 1.0, "integrator": "euler", "substeps": 3},
            "gains": {"Kc": 20.0},
        }
    )
    loop = lz.loop_of(setup)
    assert lz.run_to(loop, 50) == stop.OK
    _check_against_complex_step(loop)


def test_transition_is_the_product_of_step_jacobians():
    setup = as_setup("examples/paper.toml")
    a, b = lz.loop_of(setup), lz.loop_of(setup)
    lz.run_to(a, 200)
    lz.run_to(b, 200)
    prod = np.eye(a.N)
    for _ in range(5):
        prod = step_jacobian(a) @ prod
    tr = lz.transition_over(b, 5)
    assert tr.code == stop.OK and (tr.k0, tr.k_end) == (200, 205)
    np.testing.assert_allclose(tr.Phi * math.exp(tr.log_scale), prod, rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(a.X.q, b.X.q)  # the nominal loop advanced the same way


def test_the_nominal_loop_is_the_simulated_one():
    """Advancing the linearisation's loop gives the simulation's state bit for bit."""
    from robotfb.sim.simulate import simulate

    res = simulate({"simulation": {"duration": 0.1}})
    setup = as_setup({"simulation": {"duration": 0.1}})
    loop = lz.loop_of(setup)
    assert lz.run_to(loop, 100) == stop.OK
    np.testing.assert_array_equal(loop.X.q, res.q[-1])  # row 100: the state at sample 100
    np.testing.assert_array_equal(loop.X.v, res.dq[-1])


def test_a_delay_is_refused():
    setup = as_setup({"sensing": {"delay": 2}})
    with pytest.raises(ConfigError, match=r"\[sensing -> delay\]"):
        lz.loop_of(setup)
