"""Time of the certified ``check-gains`` (paper scenario, and the example that passes).

Prints wall and CPU seconds and the brackets at the default effort (with the sensitivity
study). The machine may be shared: CPU seconds are the steadier
number. Run: ``uv run python benchmarks/bench_check_gains.py``.
"""

from __future__ import annotations

import time
from pathlib import Path

from robotfb.config import RunConfig, load_config
from robotfb.sim.build import build
from robotfb.theorem.conditions import check_gains

EXAMPLE = Path(__file__).parent.parent / "examples" / "theorem_gains.toml"


def main() -> None:
    """One line per scenario."""
    for name, cfg in (("paper", RunConfig()), ("theorem_gains.toml", load_config(EXAMPLE))):
        s = build(cfg)
        w0, c0 = time.perf_counter(), time.process_time()
        c = check_gains(s)
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
        rc, ro = c.bounds["rho_c"], c.bounds["rho_o"]
        print(
            f"{name}: {c.verdict}, wall {wall:.1f} s, cpu {cpu:.1f} s; "
            f"rho_c [{rc.lo:.5g}, {rc.hi:.5g}], rho_o [{ro.lo:.5g}, {ro.hi:.5g}]"
        )


if __name__ == "__main__":
    main()
