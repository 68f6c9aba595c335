"""Arm URDFs of other packages with no configuration: ``robotfb simulate --robot urdf:PATH``.

Loads each URDF as a plain ``urdf:PATH`` (not the stock plugin), runs the default 20 s and prints
joints, the chosen frame, substeps and the final and max |e|. Run:
``uv run python benchmarks/arms.py``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from robotfb_stock.locate import robots_dir

from robotfb import simulate

ARMS = [
    "ur_description/urdf/ur10_robot.urdf",
    "ur_description/urdf/ur3_robot.urdf",
    "talos_data/robots/talos_left_arm.urdf",
    "xarm_description/urdf/xarm7.urdf",
    "z1_description/urdf/z1.urdf",
    "panda_description/urdf/panda.urdf",
    "kinova_description/robots/kinova.urdf",
]
HAND_WRITTEN = Path(__file__).parent.parent / "tests" / "data" / "iiwa7_nomesh.urdf"


def main() -> None:
    """Print one row per arm."""
    paths = [str(robots_dir() / a) for a in ARMS] + [str(HAND_WRITTEN)]
    head = ("urdf", "joints", "frame", "sub", "final |e| m", "max |e|")
    print("{:28s} {:>6s} {:>24s} {:>4s} {:>12s} {:>9s}".format(*head))
    for p in paths:
        res = simulate({"robot": {"name": "urdf", "path": p}})
        rp = res.settings["robot parameters"]
        e = np.linalg.norm(res.e, axis=1)
        sub = res.settings["integrator"].split(" x ")[1].split()[0]
        status = "" if res.completed else f"  STOPPED: {res.stop_cause}"
        print(
            f"{Path(p).name:28s} {rp['joints']:>6d} {rp['end-effector frame']:>24s} {sub:>4s} "
            f"{e[-1]:12.3g} {e.max():9.3g}{status}"
        )


if __name__ == "__main__":
    main()
