"""robotfb's whole closed loop against MuJoCo stepping the plant alone, side by side in one run.

Run:  uv run --group bench python benchmarks/bench_mujoco.py [--repeat N] [--duration S]

For each arm (the 7-joint KUKA-class test arm of tests/data, UR5 and Panda of example-robot-data,
all with visual and collision geometry stripped), 20 s at dt = 1 ms:

- ``mujoco rk4``: ``mujoco.rollout`` (C, open loop, no control, contacts disabled), RK4, per step,
  with the URDF's joint limits off (``mjDSBL_LIMIT``: robotfb's plant has none, so this is the
  same plant; checked: both integrate 100 RK4 steps from q = 0.1 to the same state within
  :data:`AGREE`, printed as ``plant |diff|``);
- ``mujoco rk4 limits``: the same with the joint limits MuJoCo imports from the URDF active (not
  the same plant: shown for the comparison with earlier figures only);
- ``mujoco euler``: MuJoCo's semi-implicit Euler, limits off;
- ``robotfb rk4``: the compiled closed loop (sensor, model-free observer (24)-(25), controller
  (37), RK4 plant with the substeps the run chose, printed), per control step, ``run(setup)``
  only (no build);
- ``robotfb euler``: the same loop with the plant stepped by semi-implicit Euler, one forward
  dynamics per step (``[simulation] integrator = "euler"``, one substep), against MuJoCo's
  Euler.

The ratios are robotfb's best per-step time over MuJoCo's best step with the same integrator and
the joint limits off (issue 15's goal for RK4: <= 0.75; issue 20's: <= 0.5). ``--out`` writes
the figures and the load average to JSON.

Each figure is the best of ``--repeat`` runs, with the median, of the calling thread's CPU time
(``--clock wall`` for wall time); runs of the two engines are interleaved so that the
machine's drift hits both alike. MuJoCo is a benchmark-only dependency
(the ``bench`` dependency group), not a runtime one.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
#: the clock of every figure (``--clock``): the calling thread's CPU time by default (both
#: engines run on the calling thread; on a shared machine wall time mostly measures the others)
CLOCK = [time.thread_time]
#: the largest |q - q_mujoco|, |v - v_mujoco| accepted after 100 open-loop RK4 steps
AGREE = 1e-9


def arms() -> dict[str, Path]:
    """The URDFs of the benchmark (example-robot-data for UR5 and Panda)."""
    from robotfb_stock.locate import robots_dir

    base = robots_dir()
    return {
        "iiwa7 (test arm)": ROOT / "tests" / "data" / "iiwa7_nomesh.urdf",
        "ur5": base / "ur_description" / "urdf" / "ur5_robot.urdf",
        "panda": base / "panda_description" / "urdf" / "panda.urdf",
    }


def stripped(path: Path, out_dir: Path, fixed: tuple[str, ...] = ()) -> Path:
    """A copy of ``path`` without <visual> and <collision> elements (no meshes needed), the
    joints ``fixed`` (robotfb's locked gripper fingers) made fixed so both engines step the same
    joints."""
    text = path.read_text()
    text = re.sub(r"<visual\b.*?</visual>", "", text, flags=re.S)
    text = re.sub(r"<collision\b.*?</collision>", "", text, flags=re.S)
    for j in fixed:
        text = re.sub(rf'(<joint\s+name="{re.escape(j)}"\s+type=")\w+"', r'\1fixed"', text)
    out = out_dir / path.name
    out.write_text(text)
    return out


def mujoco_model(urdf: Path, integrator: str, limits: bool = False):
    """The MuJoCo model of ``urdf`` at dt = 1 ms, contacts off, with the given integrator and
    the URDF's joint limits off (robotfb's plant has none) unless ``limits``."""
    import mujoco

    m = mujoco.MjModel.from_xml_path(str(urdf))
    m.opt.timestep = 1e-3
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    if not limits:
        m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_LIMIT)
    m.opt.integrator = {
        "rk4": mujoco.mjtIntegrator.mjINT_RK4,
        "euler": mujoco.mjtIntegrator.mjINT_EULER,
    }[integrator]
    return m


def mujoco_rollout_time(m, nstep: int) -> float:
    """Seconds of one open-loop ``mujoco.rollout`` of ``nstep`` steps from q = 0.1."""
    import mujoco
    from mujoco import rollout

    d = mujoco.MjData(m)
    d.qpos[:] = 0.1
    mujoco.mj_forward(m, d)
    size = mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    state = np.empty(size)
    mujoco.mj_getState(m, d, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    t0 = CLOCK[0]()
    rollout.rollout(m, d, state[None, :], nstep=nstep)
    return CLOCK[0]() - t0


def robotfb_setup(
    urdf: Path, duration: float, integrator: str = "rk4", null_space: bool | None = None
):
    """The built run (robot defaults of a plain ``urdf:PATH``), ready for ``run``; ``euler``:
    the plant stepped by semi-implicit Euler (one forward dynamics per step, as MuJoCo's
    Euler) with one substep; ``null_space``: the controller's null-space term (default: the
    controller's default, on for a redundant arm)."""
    from robotfb.config import parse_config
    from robotfb.sim.build import build

    sim = {"duration": duration, "integrator": integrator}
    if integrator == "euler":
        sim["substeps"] = 1
    data = {"robot": {"name": "urdf", "path": str(urdf)}, "simulation": sim}
    if null_space is not None:
        data["controller"] = {"null_space": null_space}
    return build(parse_config(data))


def plant_difference(setup, m, steps: int = 100) -> float:
    """The largest difference of q and q' between MuJoCo (``m``, RK4) and robotfb's plant
    (:func:`robotfb.sim.integrators.rk4` over the plant's kernels) after ``steps`` open-loop
    steps of 1 ms with zero torque from q = 0.1, q' = 0."""
    import mujoco

    from robotfb.sim import integrators

    d = mujoco.MjData(m)
    d.qpos[:] = 0.1
    d.qvel[:] = 0.0
    for _ in range(steps):
        mujoco.mj_step(m, d)
    robot = setup.blocks.plant
    n = setup.n
    q, v, tau = np.full(n, 0.1), np.zeros(n), np.zeros(n)
    fam, P, W, S = robot.kernels, robot.params, robot.work(), integrators.integrator_work(n)
    for _ in range(steps):
        integrators.rk4(fam, P, W, q, v, tau, 1e-3, S)
    return float(max(np.abs(q - d.qpos).max(), np.abs(v - d.qvel).max()))


def robotfb_time(setup) -> tuple[float, bool]:
    """Seconds of one ``run(setup)`` and whether it completed."""
    from robotfb.sim.simulate import run

    t0 = CLOCK[0]()
    res = run(setup)
    return CLOCK[0]() - t0, res.completed


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--clock", choices=("thread", "wall"), default="thread",
                    help="thread CPU time (default) or wall time")  # fmt: skip
    ap.add_argument("--out", default=None, help="write the figures to this JSON file")
    args = ap.parse_args()
    CLOCK[0] = time.thread_time if args.clock == "thread" else time.perf_counter
    nstep = round(args.duration / 1e-3)
    load0 = [round(x, 2) for x in os.getloadavg()]
    print(f"{args.duration:g} s at dt = 1 ms ({nstep} steps); us per step ({args.clock} "
          f"clock), best of {args.repeat} (median); load {load0}")  # fmt: skip
    head = ("arm", "plant |diff|", "mujoco rk4", "mujoco rk4 limits", "robotfb rk4", "substeps",
            "ratio rk4", "mujoco euler", "robotfb euler", "ratio euler", "ns off")  # fmt: skip
    print("{:18s} {:>12s} {:>18s} {:>18s} {:>18s} {:>8s} {:>10s} {:>18s} {:>18s} {:>11s} {:>10s}"
          .format(*head))  # fmt: skip
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, path in arms().items():
            setup = robotfb_setup(stripped(path, Path(tmp)), args.duration)
            setup_e = robotfb_setup(stripped(path, Path(tmp)), args.duration, "euler")
            # the same loop without the null-space term (a redundant arm: on by default)
            setup_off = robotfb_setup(stripped(path, Path(tmp)), args.duration, null_space=False)
            locked = tuple(getattr(setup.blocks.plant, "locked_joints", None) or ())
            urdf = stripped(path, Path(tmp), locked)
            models = {
                "rk4": mujoco_model(urdf, "rk4"),
                "rk4_limits": mujoco_model(urdf, "rk4", limits=True),
                "euler": mujoco_model(urdf, "euler"),
            }
            if models["rk4"].nv != setup.n:
                raise SystemExit(f"{name}: MuJoCo has {models['rk4'].nv} joints, robotfb {setup.n}")
            diff = plant_difference(setup, models["rk4"])
            if not diff <= AGREE:
                raise SystemExit(f"{name}: MuJoCo's and robotfb's plants differ by {diff:.3g}")
            robotfb_time(setup)  # compile or load the cached driver
            robotfb_time(setup_e)
            robotfb_time(setup_off)
            runs = (("robotfb", setup), ("robotfb_e", setup_e), ("robotfb_ns_off", setup_off))
            times: dict[str, list[float]] = {k: [] for k in (*models, *(k for k, _ in runs))}
            completed = True
            for _ in range(args.repeat):  # interleaved
                for k, m in models.items():
                    times[k].append(mujoco_rollout_time(m, nstep))
                for k, s in runs:
                    t, ok = robotfb_time(s)
                    times[k].append(t)
                    completed &= ok
            us = {k: (min(v) / nstep * 1e6, statistics.median(v) / nstep * 1e6)
                  for k, v in times.items()}  # fmt: skip
            cells = {k: f"{b:7.2f} ({m:7.2f})" for k, (b, m) in us.items()}
            ratio = us["robotfb"][0] / us["rk4"][0]
            ratio_e = us["robotfb_e"][0] / us["euler"][0]
            ratio_off = us["robotfb_ns_off"][0] / us["rk4"][0]
            flag = "" if completed else "  (a robotfb run stopped)"
            sub = setup.config.simulation.substeps
            print(f"{name:18s} {diff:12.2e} {cells['rk4']:>18s} {cells['rk4_limits']:>18s} "
                  f"{cells['robotfb']:>18s} {sub:8d} {ratio:9.2f}x {cells['euler']:>18s} "
                  f"{cells['robotfb_e']:>18s} {ratio_e:10.2f}x "
                  f"{ratio_off:9.2f}x{flag}")  # fmt: skip
            rows[name] = {
                "plant |diff| after 100 steps": diff,
                "us per step (best, median)": us,
                "substeps": sub,
                "ratio rk4 (limits off)": ratio,
                "ratio euler": ratio_e,
                "ratio rk4, null space off": ratio_off,
                "completed": completed,
            }
    load1 = [round(x, 2) for x in os.getloadavg()]
    print(f"load at the end {load1}")
    if args.out:
        out = {"duration": args.duration, "repeat": args.repeat, "clock": args.clock,
               "load before, after": [load0, load1], "arms": rows}  # fmt: skip
        Path(args.out).write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
