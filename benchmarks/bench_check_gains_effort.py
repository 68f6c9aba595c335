"""Do the near-threshold cases of issue 26 get decided with ``--effort 4``?

The gains of examples/theorem_gains.toml with Kc = 899.5, or with Ko1 = 7.7e7, on the region
of the issue (sigma floor sigma_min(J(q0)) = 0.1065..., the default before the 1% margin),
checked at effort 1 and 4 (the tolerances follow the effort). Writes the status of (51) and
(52), the brackets and the times as JSON.

    uv run python benchmarks/bench_check_gains_effort.py [OUT.json]
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from pathlib import Path

from robotfb.config import load_config
from robotfb.sim.build import build
from robotfb.theorem import planar2_loop as P
from robotfb.theorem.check_region import plant2
from robotfb.theorem.conditions import check_gains
from robotfb.theorem.interval import Interval

EXAMPLE = Path(__file__).parent.parent / "examples" / "theorem_gains.toml"


def main(out: Path) -> None:
    res = []
    for name, change in (("Kc = 899.5", {"Kc": 899.5}), ("Ko1 = 7.7e7", {"Ko1": 7.7e7})):
        cfg = load_config(EXAMPLE)
        cfg = cfg.model_copy(update={"gains": cfg.gains.model_copy(update=change)})
        s = build(cfg)
        p = plant2(s, 1.0)
        floor = float(P.sigma_min_J(p, P.cos(Interval(s.initial.q0[1]))).lo)
        for effort in (1.0, 4.0):
            w0, c0 = time.perf_counter(), time.process_time()
            c = check_gains(s, effort=effort, sensitivity=False, sigma_floor=floor)
            rows = {r.name: r.status for r in c.conditions if r.name in ("(51)", "(52)")}
            res.append(
                {
                    "case": name,
                    "effort": effort,
                    "sigma_floor": floor,
                    "verdict": c.verdict,
                    "conditions": rows,
                    "rho_c": [c.bounds["rho_c"].lo, c.bounds["rho_c"].hi],
                    "rho_o": [c.bounds["rho_o"].lo, c.bounds["rho_o"].hi],
                    "kn_interval": None if c.kn_interval is None else list(c.kn_interval),
                    "tolerance": c.region.get("bnb_tolerance"),
                    "wall_s": round(time.perf_counter() - w0, 1),
                    "cpu_s": round(time.process_time() - c0, 1),
                    "load_after": os.getloadavg(),
                    "reasons": c.reasons,
                }
            )
            print(json.dumps(res[-1]), flush=True)
    out.write_text(json.dumps(res, indent=1, default=lambda x: None if math.isnan(x) else x))


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "benchmarks/check_gains_effort.json"))
