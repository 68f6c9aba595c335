"""Where one control step of a URDF arm's compiled closed loop spends its time, per kernel.

Run:  uv run python benchmarks/profile_step.py [--robot ur5] [--reps N]

Each kernel of the tree family (:mod:`robotfb.robots.tree_family`, over :mod:`robotfb.robots.tree`)
is called ``N`` times in a compiled loop at a representative state (q = q0 + 0.1, random v of
0.5 rad/s, the run's torque); the figure is the best of 5 such loops, in ns per call of the
thread's CPU time (``time.thread_time``: on a shared machine wall time mostly measures the
other processes). Then the
stages of one step are summed as the driver composes them (``task_context`` + ``torque`` of
:mod:`robotfb.control.task_space`, four ``accel`` of RK4) and compared with the whole loop's
time per step measured by ``run`` on the same setup (20 s at 1 kHz, best of 3): the difference is
the observer, sensing, metrics, recording and the driver's bookkeeping.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

# a numba cache of its own: the kernels compiled here for these loops, cached next to the
# driver's, made the driver loaded afterwards about 30% slower (measured)
os.environ.setdefault("NUMBA_CACHE_DIR", tempfile.mkdtemp(prefix="robotfb-profile-"))

import numpy as np
from numba import njit

from robotfb.robots import linalg, tree
from robotfb.robots import tree_family as TF

REPS = 20000
# numba reference counting off, as in the driver (with it on, each array passed to a kernel
# costs a pair of atomic reference-count updates per call)


@njit(cache=True, _nrt=False)
def _loop(fn, P, W, a, b, c, d, e, reps):
    for _ in range(reps):
        fn(P, W, a, b, c, d, e)


def _timed(fn, args, reps: int) -> float:
    """Best of 5 loops of ``reps`` calls of ``fn(*args)``: ns per call."""
    best = np.inf
    for _ in range(5):
        t0 = time.thread_time()
        fn(*args, reps)
        best = min(best, time.thread_time() - t0)
    return best / reps * 1e9


# kernel adaptors with one signature (P, W, a, b, c, d, e) for _loop
@njit(cache=True, _nrt=False)
def k_fk(P, W, q, v, tau, w, out):
    tree.trig(q, W.CS[TF._CST])
    tree.fk(P.TI, P.TF, q, W.R, W.p, W.B6[TF._S], W.CS[TF._CST])


@njit(cache=True, _nrt=False)
def k_inertias(P, W, q, v, tau, w, out):
    tree.inertias(P.TF, W.R, W.p, W.IN[TF._IC])


@njit(cache=True, _nrt=False)
def k_composite(P, W, q, v, tau, w, out):
    tree.composite(P.TI, W.IN[TF._IC], W.IN[TF._CC])


@njit(cache=True, _nrt=False)
def k_crba(P, W, q, v, tau, w, out):
    tree.crba(P.TI, P.TF, W.B6[TF._S], W.IN[TF._CC], W.M)


@njit(cache=True, _nrt=False)
def k_rnea(P, W, q, v, tau, w, out):
    tree.bilinear_rnea(P.TI, P.TG, W.B6[TF._S], W.IN[TF._IC], v, w, True, out, W.B6[TF._V],
                       W.B6[TF._WV], W.B6[TF._A], W.B6[TF._F])  # fmt: skip


@njit(cache=True, _nrt=False)
def k_chol(P, W, q, v, tau, w, out):
    tree.crba(P.TI, P.TF, W.B6[TF._S], W.IN[TF._CC], W.M)
    linalg.cholesky_solve(W.M, tau, out)


@njit(cache=True, _nrt=False)
def k_accel(P, W, q, v, tau, w, out):
    W.iw[0] = 0  # a new configuration (the memo misses)
    TF.accel(P, W, q, w, v, tau, out)


@njit(cache=True, _nrt=False)
def k_accel_hit(P, W, q, v, tau, w, out):
    TF.mass(P, W, W.AL[0])  # (M into the memo as the controller leaves it; into scratch)
    W.iw[3] = 0  # (AL[0] is the solve's factor)
    TF.accel(P, W, q, w, v, tau, out)


def main() -> None:
    from robotfb.config import parse_config
    from robotfb.control.task_space import control_work, task_context, torque
    from robotfb.sim.build import build
    from robotfb.sim.simulate import run

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default="ur5")
    ap.add_argument("--reps", type=int, default=REPS)
    args = ap.parse_args()
    setup = build(parse_config({"robot": {"name": args.robot}, "simulation": {"duration": 20}}))
    robot = setup.blocks.plant
    fam, P, W = robot.kernels, robot.params, robot.work()
    n = robot.n
    rng = np.random.default_rng(0)
    q = np.asarray(setup.initial.q0, float) + 0.1
    v = rng.normal(0.0, 0.5, n)
    w = rng.normal(0.0, 0.5, n)
    tau = robot.gravity(q).copy()
    out = np.zeros(n)
    fam.prepare(P, W, q)
    reps = args.reps
    ns: dict[str, float] = {}
    for name, k in (("fk", k_fk), ("link inertias", k_inertias), ("composite", k_composite),
                    ("crba (M)", k_crba), ("bilinear rnea (Vm w + G)", k_rnea)):  # fmt: skip
        ns[name] = _timed(_loop, (k, P, W, q, v, tau, w, out), reps)
    ns["cholesky solve"] = _timed(_loop, (k_chol, P, W, q, v, tau, w, out), reps) - ns["crba (M)"]
    z = np.zeros(n)
    ns["accel (one forward dynamics)"] = _timed(_loop, (k_accel, P, W, q, v, tau, z, out), reps)
    ns["accel at the reading's q (memo hit, + M copy)"] = _timed(
        _loop, (k_accel_hit, P, W, q, v, tau, np.zeros(n), out), reps
    )

    # the controller's stages as the driver calls them
    mt = setup.blocks.trajectory.n
    C = control_work(n, mt)
    xd, xd1, xd2 = (np.ascontiguousarray(a[:, 0]) for a in setup.blocks.trajectory.derivatives(
        np.array([0.3]), 2))  # fmt: skip
    alpha, Kc, info = (
        float(setup.blocks.gains.alpha),
        np.asarray(setup.blocks.gains.Kc, float),
        np.zeros(2),
    )
    t_ctx = _timed(_ctx_loop, (task_context, fam, P, W, q, xd, xd1, alpha, C, info), reps)
    t_tq = _timed(_tq_loop, (torque, fam, P, W, alpha, Kc, xd1, xd2, q, v, C, out), reps)
    ns["task_context (prepare, J, cond test, e, solve)"] = t_ctx
    ns["torque (Jdot w, solve, M, Vm w + G, Fd)"] = t_tq

    run(setup)  # compile / load
    best = min(_whole(setup, run) for _ in range(3))
    n_steps = setup.config.simulation.n_steps + 1
    step = best / n_steps * 1e9
    sub = setup.config.simulation.substeps
    hit = ns["accel at the reading's q (memo hit, + M copy)"]
    plant = (4 * sub - 1) * ns["accel (one forward dynamics)"] + hit
    ns[f"plant: RK4 x {sub} substeps = {4 * sub} accel (the first a memo hit)"] = plant
    ns["observer, sensing, metrics, recording, bookkeeping (rest)"] = step - plant - t_ctx - t_tq
    ns["whole step (run, 20 s, best of 3)"] = step
    print(f"{args.robot}: {n} joints, task size {mt}; ns per call, best of 5 x {reps}")
    for k, t in ns.items():
        print(f"  {k:62s} {t:8.0f} {100 * t / step:5.0f}%")


@njit(cache=True, _nrt=False)
def _ctx_loop(tc, fam, P, W, q, xd, xd1, alpha, C, info, reps):
    for _ in range(reps):
        tc(fam, P, W, q, xd, xd1, alpha, np.inf, C, info)


@njit(cache=True, _nrt=False)
def _tq_loop(tq, fam, P, W, alpha, Kc, xd1, xd2, q, v, C, out, reps):
    for _ in range(reps):
        tq(fam, P, W, alpha, Kc, xd1, xd2, q, q, v, C, out)


def _whole(setup, run) -> float:
    t0 = time.thread_time()
    run(setup)
    return time.thread_time() - t0


if __name__ == "__main__":
    main()
