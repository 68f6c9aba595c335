"""Numbers of docs/stability.md: the sampled-loop check of ``robotfb stability`` for the paper's
scenario (dt = 1 ms and 40 ms), theorem_gains at 1 ms, a circle of period 2 s at 2 ms with the
implicit and the zoh observer, the largest stable dt and roa's empirical dt boundary at two
tolerances.

    uv run python benchmarks/stability.py [OUT.json]   (default benchmarks/stability.json)
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from robotfb.config import load_config, parse_config
from robotfb.explore.roa import dt_limit
from robotfb.explore.spec import Base
from robotfb.sim.build import build
from robotfb.sim.simulate import simulate
from robotfb.theorem import floquet
from robotfb.tomlfile import read_toml


def main(out: Path) -> None:
    res: dict[str, object] = {}
    paper = load_config("examples/paper.toml")
    for name, path, dt in (
        ("paper_1ms", "examples/paper.toml", 1e-3),
        ("paper_40ms", "examples/paper.toml", 0.04),
        ("theorem_gains_1ms", "examples/theorem_gains.toml", 1e-3),
    ):
        t0 = time.perf_counter()
        chk = floquet.check(build(floquet.with_dt(load_config(path), dt), path))
        res[name] = {**chk.as_dict(), "wall_s": round(time.perf_counter() - t0, 2)}
    for disc in ("implicit", "zoh"):  # a whole number of samples per period: Floquet
        cfg = {"trajectory": {"name": "circle", "period": 2.0},
               "observer": {"name": "model-free", "discretization": disc},
               "simulation": {"dt": 0.002, "duration": 16.0}}  # fmt: skip
        chk = floquet.check(build(parse_config(cfg)))
        run = simulate(cfg)
        res[f"circle_2s_2ms_{disc}"] = {
            **chk.as_dict(),
            "simulation_completed": run.completed,
            "simulation_max_abs_e_last_2s": float(abs(run.e[-1000:]).max()),
        }
    t0 = time.perf_counter()
    res["paper_max_dt"] = {
        **floquet.max_dt(paper, "examples/paper.toml"),
        "wall_s": round(time.perf_counter() - t0, 2),
    }
    base = Base.of(read_toml("examples/paper.toml"), "examples/paper.toml")
    for tol in (1e-3, 1e-2):
        res[f"paper_roa_dt_tol_{tol:g}"] = dt_limit(base, tol=tol)
    out.write_text(json.dumps(res, indent=1, default=str) + "\n")
    print(json.dumps(res, indent=1, default=str))


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "benchmarks/stability.json"))
