"""Kernels called through their address (robotfb.kernels.Bound) and records behind a pointer
(robotfb.kernels.Packed): the same numbers as calling the kernel directly, and a caller whose
type does not depend on the record it passes along."""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import typeof

from robotfb.kernels import Bound, ErasedType, Packed, kernel, packed

RecA = namedtuple("RecA", "gain offset")
RecB = namedtuple("RecB", "w")


@kernel(cache=False)
def step_a(P, st, inp, qh, qhd, work):
    for i in range(st.size):
        qh[i] = P.gain * inp[i] + P.offset[i]
        qhd[i] = st[i] - qh[i]
        work[i] = qh[i] * qhd[i]


@kernel(cache=False)
def step_b(P, st, inp, qh, qhd, work):
    for i in range(st.size):
        qh[i] = P.w[i, 0] * inp[i] - P.w[i, 1] * st[i]
        qhd[i] = 2.0 * qh[i]
        work[i] = -qh[i]


@kernel(cache=False)
def caller(f, h, st, inp, qh, qhd, work):
    f(h, st, inp, qh, qhd, work)


def _arrays(n, seed):
    rng = np.random.default_rng(seed)
    return rng.standard_normal(n), rng.standard_normal(n), np.zeros(n), np.zeros(n), np.zeros(n)


def test_a_bound_kernel_gives_what_a_direct_call_gives():
    rec = RecA(1.7, np.linspace(-1.0, 1.0, 4))
    st, inp, *out = _arrays(4, 1)
    b = Bound(step_a, tuple(typeof(x) for x in (rec, st, inp, *out)))
    assert b.address > 0 and "step_a" not in str(b.numba_type)  # typed by its signature only
    caller(b, rec, st, inp, *out)
    ref = [np.zeros(4) for _ in range(3)]
    step_a.py_func(rec, st, inp, *ref)  # the Python function: an independent evaluation
    for got, want in zip(out, ref, strict=True):
        np.testing.assert_array_equal(got, want)


def test_packed_records_share_one_caller_and_give_the_direct_results():
    recs = [RecA(0.3, np.arange(5.0)), RecB(np.arange(10.0).reshape(5, 2) / 7.0)]
    kernels = [step_a, step_b]
    for rec, k in zip(recs, kernels, strict=True):
        st, inp, *out = _arrays(5, 2)
        b = Bound(k, tuple(typeof(x) for x in (rec, st, inp, *out)))
        tramp, pk = packed(b, rec)
        assert isinstance(pk, Packed) and typeof(pk) == ErasedType()
        assert tramp.numba_type.argtypes[0] == ErasedType()
        caller(tramp, pk, st, inp, *out)
        ref = [np.zeros(5) for _ in range(3)]
        k.py_func(rec, st, inp, *ref)
        for got, want in zip(out, ref, strict=True):
            np.testing.assert_array_equal(got, want)
    # two records of different types, two kernels: one caller for both
    assert len([s for s in caller.signatures if s[1] == ErasedType()]) == 1


def test_a_packed_record_sees_later_changes_of_its_arrays():
    rec = RecA(2.0, np.zeros(3))
    st, inp, *out = _arrays(3, 3)
    b = Bound(step_a, tuple(typeof(x) for x in (rec, st, inp, *out)))
    tramp, pk = packed(b, rec)
    rec.offset[:] = 5.0  # the buffer holds the array's address, not a copy
    caller(tramp, pk, st, inp, *out)
    np.testing.assert_array_equal(out[0], 2.0 * inp + 5.0)
