"""Conformance checks any Observer plugin should pass (robotfb's tests run them on every
registered observer and every option value of its Options model; plugin authors can call
:func:`check_observer` in their own tests).
"""

from __future__ import annotations

import typing
from typing import Any

import numpy as np

from robotfb.kernels import has_kernels
from robotfb.observers.base import Array, Observer, observer_input


def option_variants(cls: Any) -> list[dict[str, Any]]:
    """The default options of an observer class, then one variant per other value of each
    ``Literal`` field and per flipped ``bool`` field of its ``Options`` model."""
    out: list[dict[str, Any]] = [{}]
    opts = cls.Options
    if opts is None:
        return out
    for field, info in opts.model_fields.items():
        ann = info.annotation
        if typing.get_origin(ann) is typing.Literal:
            out += [{field: v} for v in typing.get_args(ann) if v != info.default]
        elif ann is bool:
            out.append({field: not info.default})
    return out


def check_observer(obs: Observer, steps: int = 200, seed: int = 0) -> dict[str, Any]:
    """Run ``obs`` on a random walk of readings and check the Observer contract.

    Checks: ``init``/``step`` shapes, finite estimates, ``qh = q`` for an observer that does not
    estimate q, the state passed in left unmodified, determinism (two passes, bit for bit), and
    for an observer with kernels that its Python ``step`` and its kernel interpreted
    (``kernels.step.py_func``) give the same bits: the compiled step is the Python step.

    Returns
    -------
    dict
        ``steps`` and ``kernels`` (whether the compiled step was compared).

    Raises
    ------
    AssertionError
        Naming the first broken rule.
    """
    n = obs.n
    rng = np.random.default_rng(seed)
    qs = np.cumsum(rng.normal(0, 1e-3, (steps, n)), axis=0) + 0.4
    passes = []
    compiled = has_kernels(obs)
    for _ in range(2):
        st = np.asarray(obs.init(qs[0], np.zeros(n), np.zeros(n)), dtype=float)
        seq = []
        for k, q in enumerate(qs):
            inp = observer_input(q, np.full(n, 0.01), np.full(n, 0.1), np.full(n, 0.01),
                                 np.zeros(n))  # fmt: skip
            before = st.copy()
            nxt, qh, v = obs.step(st, inp)
            assert np.array_equal(st, before), "step modified the state passed in"
            assert qh.shape == (n,) and v.shape == (n,), "estimates must have shape (n,)"
            assert nxt.shape == st.shape, "the state changed size"
            assert np.all(np.isfinite(qh)) and np.all(np.isfinite(v)), f"non-finite at {k}"
            if not obs.estimates_position:
                assert np.array_equal(qh, q), "an observer without q estimate must return q"
            if compiled:
                _same_as_interpreted(obs, st, inp, nxt, qh, v)
            seq.append(np.concatenate([qh, v]))
            st = np.asarray(nxt, dtype=float)
        passes.append(np.array(seq))
    assert np.array_equal(passes[0], passes[1]), "not deterministic"
    return {"steps": steps, "kernels": compiled}


def _same_as_interpreted(obs: Any, st: Array, inp: Any, nxt: Array, qh: Array, v: Array) -> None:
    s2, qh2, v2 = st.copy(), np.empty(obs.n), np.empty(obs.n)
    obs.kernels.step.py_func(obs.params, s2, inp, qh2, v2, np.zeros(max(obs.work_size, 1)))
    assert np.array_equal(s2, nxt), "compiled step != interpreted step (state)"
    assert np.array_equal(qh2, qh) and np.array_equal(v2, v), "compiled != interpreted (qh, v)"
