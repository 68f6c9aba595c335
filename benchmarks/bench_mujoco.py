"""robotfb's whole closed loop against MuJoCo stepping the plant alone, side by side in one run.

Run:  uv run --group bench python benchmarks/bench_mujoco.py [--repeat N] [--duration S]

For each arm (the 7-joint KUKA-class test arm of tests/data, UR5 and Panda of example-robot-data,
all with visual and collision geometry stripped), 20 s at dt = 1 ms:

- ``mujoco rk4``: ``mujoco.rollout`` (C, open loop, no control, contacts disabled), RK4, per step;
- ``mujoco euler``: the same with MuJoCo's semi-implicit Euler;
- ``robotfb rk4``: the compiled closed loop (sensor, model-free observer (24)-(25), controller
  (37), RK4 plant with the substeps the run chose, printed), per control step, ``run(setup)``
  only (no build);
- ``robotfb euler``: the same loop with the plant stepped by semi-implicit Euler, one forward
  dynamics per step (``[simulation] integrator = "euler"``, one substep), against MuJoCo's
  Euler.

The ratios are robotfb's best per-step time over MuJoCo's best step with the same integrator
(issue 15's goal for RK4: <= 0.75).

Each figure is the best of ``--repeat`` runs, with the median, of the calling thread's CPU time
(``--clock wall`` for wall time); runs of the two engines are interleaved so that the
machine's drift hits both alike. MuJoCo is a benchmark-only dependency
(the ``bench`` dependency group), not a runtime one.
"""

from __future__ import annotations

import argparse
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


def mujoco_model(urdf: Path, integrator: str):
    """The MuJoCo model of ``urdf`` at dt = 1 ms, contacts off, with the given integrator."""
    import mujoco

    m = mujoco.MjModel.from_xml_path(str(urdf))
    m.opt.timestep = 1e-3
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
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


def robotfb_setup(urdf: Path, duration: float, integrator: str = "rk4"):
    """The built run (robot defaults of a plain ``urdf:PATH``), ready for ``run``; ``euler``:
    the plant stepped by semi-implicit Euler (one forward dynamics per step, as MuJoCo's
    Euler) with one substep."""
    from robotfb.config import parse_config
    from robotfb.sim.build import build

    sim = {"duration": duration, "integrator": integrator}
    if integrator == "euler":
        sim["substeps"] = 1
    cfg = parse_config({"robot": {"name": "urdf", "path": str(urdf)}, "simulation": sim})
    return build(cfg)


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
    args = ap.parse_args()
    CLOCK[0] = time.thread_time if args.clock == "thread" else time.perf_counter
    nstep = round(args.duration / 1e-3)
    print(f"{args.duration:g} s at dt = 1 ms ({nstep} steps); us per step ({args.clock} "
          f"clock), best of {args.repeat} (median)")  # fmt: skip
    head = ("arm", "mujoco rk4", "robotfb rk4", "substeps", "ratio rk4", "mujoco euler",
            "robotfb euler", "ratio euler")  # fmt: skip
    print("{:18s} {:>18s} {:>18s} {:>8s} {:>10s} {:>18s} {:>18s} {:>11s}".format(*head))
    with tempfile.TemporaryDirectory() as tmp:
        for name, path in arms().items():
            setup = robotfb_setup(stripped(path, Path(tmp)), args.duration)
            setup_e = robotfb_setup(stripped(path, Path(tmp)), args.duration, "euler")
            locked = tuple(getattr(setup.blocks.plant, "locked_joints", None) or ())
            urdf = stripped(path, Path(tmp), locked)
            models = {k: mujoco_model(urdf, k) for k in ("rk4", "euler")}
            if models["rk4"].nv != setup.n:
                raise SystemExit(f"{name}: MuJoCo has {models['rk4'].nv} joints, robotfb {setup.n}")
            robotfb_time(setup)  # compile or load the cached driver
            robotfb_time(setup_e)
            times: dict[str, list[float]] = {"rk4": [], "euler": [], "robotfb": [], "robotfb_e": []}
            completed = True
            for _ in range(args.repeat):  # interleaved
                for k, m in models.items():
                    times[k].append(mujoco_rollout_time(m, nstep))
                for k, s in (("robotfb", setup), ("robotfb_e", setup_e)):
                    t, ok = robotfb_time(s)
                    times[k].append(t)
                    completed &= ok
            us = {k: (min(v) / nstep * 1e6, statistics.median(v) / nstep * 1e6)
                  for k, v in times.items()}  # fmt: skip
            cells = {k: f"{b:7.2f} ({m:7.2f})" for k, (b, m) in us.items()}
            ratio = us["robotfb"][0] / us["rk4"][0]
            ratio_e = us["robotfb_e"][0] / us["euler"][0]
            flag = "" if completed else "  (a robotfb run stopped)"
            sub = setup.config.simulation.substeps
            print(f"{name:18s} {cells['rk4']:>18s} {cells['robotfb']:>18s} {sub:8d} "
                  f"{ratio:9.2f}x {cells['euler']:>18s} {cells['robotfb_e']:>18s} "
                  f"{ratio_e:10.2f}x{flag}")  # fmt: skip


if __name__ == "__main__":
    main()
