"""Drawing time of every figure a command writes after Ctrl-C (issue 25).

usage: uv run python benchmarks/bench_figures.py [--before SRC] [--png DIR] [--rounds N]

Per figure, in a fresh process (as after a Ctrl-C: matplotlib and pyplot imported, as
``robotfb.cli.outputs.check_plot`` does, nothing drawn yet): the time to build the figure and
save it as PNG at the command's dpi, the first time (``cold_s``, fonts and caches loaded) and
then the median of 3 more (``warm_s``). Inputs (made once, pickled): a 200 s and a 50000 s
``simulate`` run (``simulate --plot``, dpi 110); ``compare -o kalman --seeds 8 --duration 5
--noise 1e-4`` (``compare --plot``, dpi 110; the band does not grow with the seeds); 5000 roa
samples (``roa --plot``); 2000 rows over one key and a 40 x 50 grid (``sweep --plot``); a
500-trial study (``tune --plot``). ``--before SRC``: the same, interleaved, with the ``robotfb`` of
``SRC`` (the previous commit's ``src``) on ``PYTHONPATH``. Each figure is timed in ``--rounds``
processes (default 3; the median). ``--png DIR`` keeps the PNGs (``DIR/this``, ``DIR/before``:
to compare them side by side). Results in ``benchmarks/results_figures.json``.
"""

from __future__ import annotations

import json
import os
import pickle
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
OUT = HERE / "results_figures.json"
FIGURES = ("run 200 s", "run 50000 s", "compare", "roa", "sweep 1 key", "sweep 2 keys", "tune")


class Region:
    """The attributes of :class:`robotfb.explore.roa.Region` that ``figure_roa`` reads."""

    def __init__(self, n: int) -> None:
        import numpy as np

        rng = np.random.default_rng(0)
        self.plane = rng.uniform(-0.3, 0.3, size=(n, 2))
        self.plane_labels = ("qt1(0)", "qt2(0)")
        self.z0 = np.hypot(*self.plane.T) * 30 + rng.random(n)
        self.status = np.where(self.z0 < 8, "converged", np.where(self.z0 < 10, "bounded",
                                                                   "stopped")).tolist()  # fmt: skip
        self.theorem_radius, self.theorem_verdict = 2.5, "pass"

    def radius(self) -> tuple[float, float]:
        return 8.0, 8.1


def make_inputs(path: Path) -> None:
    """The inputs every figure is drawn from, pickled into ``path``."""
    from robotfb import simulate
    from robotfb.analysis.compare import compare
    from robotfb.config import parse_config

    runs = {d: simulate({"simulation": {"duration": d}}) for d in (200.0, 50000.0)}
    cfg = parse_config({"simulation": {"duration": 5.0}, "sensing": {"noise_std": 1e-4}})
    rows = compare(cfg, ["kalman"], seeds=8)
    path.write_bytes(pickle.dumps({"runs": runs, "compare": rows}))


def _sweep_rows(two: bool) -> list[dict]:
    import numpy as np

    rng = np.random.default_rng(0)
    rows = []
    pts = [(kc, dt) for kc in np.linspace(5, 50, 50) for dt in np.geomspace(1e-4, 1e-2, 40)]
    pts = pts if two else [(kc, 1e-3) for kc in np.linspace(5, 50, 2000)]
    for i, (kc, dt) in enumerate(pts):
        st = "stopped" if i % 97 == 0 else "completed"
        rows.append({"status": st, "gains.Kc": float(kc), "simulation.dt": float(dt),
                     "rms_abs_e_tail": float(1e-3 / kc * (1 + 0.1 * rng.random()))})  # fmt: skip
    return rows


def _tuned(n: int) -> object:
    from types import SimpleNamespace

    import optuna
    from optuna.distributions import FloatDistribution

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study()
    dist = {"gains.Kc": FloatDistribution(5, 50)}
    for k in range(n):
        kc = 5 + 45 * ((k * 0.618) % 1)
        study.add_trial(optuna.trial.create_trial(params={"gains.Kc": kc}, distributions=dist,
                                                  values=[1e-3 / kc]))  # fmt: skip
    done = study.get_trials(deepcopy=False)
    return SimpleNamespace(study=study, metrics=["rms_abs_e_tail"], feasible=lambda: done,
                           best=lambda: [min(done, key=lambda t: t.values[0])])  # fmt: skip


def child(name: str, inputs: Path, png: Path) -> dict:
    """In a fresh process: the cold and the warm time of one figure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot  # as check_plot does before the run

    data = pickle.loads(inputs.read_bytes())
    from robotfb.analysis.compare import plot_compare
    from robotfb.explore.plots import plot_roa, plot_sweep, plot_tune
    from robotfb.plots import plot_run

    tuned, reg = _tuned(500), Region(5000)
    one, two = _sweep_rows(False), _sweep_rows(True)
    draw = {
        "run 200 s": lambda p: plot_run(data["runs"][200.0], p, dpi=110),
        "run 50000 s": lambda p: plot_run(data["runs"][50000.0], p, dpi=110),
        "compare": lambda p: plot_compare(data["compare"], str(p), dpi=110),
        "roa": lambda p: plot_roa(reg, p),
        "sweep 1 key": lambda p: plot_sweep(one, ["gains.Kc"], "rms_abs_e_tail", p),
        "sweep 2 keys": lambda p: plot_sweep(two, ["gains.Kc", "simulation.dt"],
                                             "rms_abs_e_tail", p, log_keys=["simulation.dt"]),
    }  # fmt: skip
    draw["tune"] = lambda p: plot_tune(tuned, p)
    times = []
    for _ in range(4):
        t0 = time.perf_counter()
        draw[name](png)
        times.append(time.perf_counter() - t0)
    return {"cold_s": round(times[0], 3), "warm_s": round(statistics.median(times[1:]), 3)}


def _child(name: str, inputs: Path, png: Path, src: str | None) -> dict:
    """:func:`child` in a fresh interpreter (``src``: the ``robotfb`` sources it imports)."""
    code = (
        f"import sys; sys.path.insert(0, {str(HERE)!r}); import bench_figures as b, json;"
        f"from pathlib import Path; print(json.dumps(b.child({name!r}, "
        f"Path({str(inputs)!r}), Path({str(png)!r}))))"
    )
    env = dict(os.environ)
    if src is not None:
        env["PYTHONPATH"] = src
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    if p.returncode:
        raise SystemExit(f"{name}: {p.stderr.strip().splitlines()[-1]}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def main(argv: list[str]) -> None:
    before = argv[argv.index("--before") + 1] if "--before" in argv else None
    keep = Path(argv[argv.index("--png") + 1]) if "--png" in argv else None
    rounds = int(argv[argv.index("--rounds") + 1]) if "--rounds" in argv else 3
    labels = {"this": None, **({"before": before} if before else {})}
    whole = json.loads(OUT.read_text()) if OUT.is_file() else {}
    res: dict = {k: {"load_1min": round(os.getloadavg()[0], 2)} for k in labels}
    with tempfile.TemporaryDirectory() as d:
        inputs = Path(d, "inputs.pkl")
        make_inputs(inputs)
        for name in FIGURES:
            got: dict[str, list[dict]] = {k: [] for k in labels}
            for _ in range(rounds):  # interleaved: the load of the machine is shared
                for label, src in labels.items():
                    png = (keep or Path(d)) / label / f"{name.replace(' ', '_')}.png"
                    png.parent.mkdir(parents=True, exist_ok=True)
                    got[label].append(_child(name, inputs, png, src))
            for label, rs in got.items():
                res[label][name] = {
                    k: round(statistics.median(r[k] for r in rs), 3) for k in ("cold_s", "warm_s")
                }
                print(label, name, res[label][name], flush=True)
    for label in labels:
        res[label]["load_1min_after"] = round(os.getloadavg()[0], 2)
        whole[label] = res[label]
    whole["note"] = (
        "seconds to build a figure and save it as PNG in a fresh process (matplotlib imported "
        f"first): cold = the first, warm = median of the next 3; median over {rounds} "
        "processes, the versions interleaved ('before': --before SRC on PYTHONPATH)"
    )
    OUT.write_text(json.dumps(whole, indent=1) + "\n")
    print("wrote", OUT)


if __name__ == "__main__":
    main(sys.argv[1:])
