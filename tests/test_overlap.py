"""The overlap check finds a legend or inset over plotted data and passes one beside it; the
sweep, tune and region-of-attraction figures keep their legends off the data."""

import itertools
import math
from types import SimpleNamespace

import matplotlib
import numpy as np
import pytest

from robotfb.explore.plots import figure_roa, figure_sweep, figure_tune
from robotfb.view.overlap import legend_outside, overlaps

matplotlib.use("Agg")
import matplotlib.pyplot as plt


def test_a_legend_over_a_line_is_found_and_one_beside_it_is_not():
    fig, ax = plt.subplots()
    t = np.linspace(0, 1, 500)
    ax.plot(t, np.full_like(t, 0.5), label="flat")
    ax.set_ylim(0, 1)
    ax.legend(loc="center")  # on the line
    assert overlaps(fig) and "covers" in overlaps(fig)[0]
    legend_outside(ax)
    fig.set_layout_engine("constrained")
    assert overlaps(fig) == []
    plt.close(fig)


def test_an_inset_over_data_is_found():
    fig, ax = plt.subplots()
    x = np.linspace(0, 1, 400)
    ax.plot(x, x)
    ins = ax.inset_axes((0.3, 0.3, 0.4, 0.4))  # across the diagonal
    ins.plot([0, 1], [0, 1])
    assert any("inset" in o for o in overlaps(fig))
    plt.close(fig)


def _rows():
    rows = []
    for i, kc in enumerate([5.0, 10.0, 20.0]):
        for j, dt in enumerate([0.001, 0.01, 0.06]):
            stopped = (i, j) == (2, 2)
            rows.append(
                {
                    "gains.Kc": kc,
                    "simulation.dt": dt,
                    "status": "stopped" if stopped else "completed",
                    "rms_abs_e_tail": math.nan if stopped else 1e-3 * (1 + i) * (1 + 3 * j),
                }
            )
    return rows


@pytest.mark.parametrize("keys", [["gains.Kc"], ["gains.Kc", "simulation.dt"]])
@pytest.mark.parametrize("grid", [True, False])
def test_sweep_figures_label_units_and_keep_legends_off(keys, grid):
    fig = figure_sweep(_rows(), keys, "rms_abs_e_tail", grid=grid)
    assert overlaps(fig) == []
    ax = fig.axes[0]
    assert ax.get_xlabel() == "controller gain Kc [1/s]"
    if len(keys) == 2:
        assert ax.get_ylabel() == "sample period dt [s]"
        assert fig.axes[1].get_ylabel().startswith("RMS |e|, tail window [m]")  # colour bar
    else:
        assert ax.get_ylabel() == "RMS |e|, tail window [m]"
    assert "1 stopped" in ax.get_title()
    plt.close(fig)


def test_tune_figure_shows_every_front_point():
    import optuna
    from optuna.distributions import FloatDistribution

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(directions=["minimize", "minimize"])
    dist = {"gains.Kc": FloatDistribution(1, 100, log=True)}
    for k in range(30):
        kc = 1.0 + 3 * k
        study.add_trial(optuna.trial.create_trial(params={"gains.Kc": kc}, distributions=dist,
                                                  values=[1 / kc, kc]))  # fmt: skip
    done = study.get_trials(deepcopy=False)
    tuned = SimpleNamespace(study=study, metrics=["rms_abs_e_rest", "tau_tv_per_s"],
                            feasible=lambda: done, best=lambda: done)  # fmt: skip
    fig = figure_tune(tuned)
    assert overlaps(fig) == []
    front = fig.axes[-1]
    assert front.get_xlabel() == "RMS |e| after 10 s [m]"
    assert "Pareto front (30 points)" in [t.get_text() for t in front.get_legend().get_texts()]
    plt.close(fig)


def test_roa_figure_ticks_do_not_collide():
    rng = np.random.default_rng(1)
    z0 = 30 + 15 * rng.random(40)  # within one decade: the case of 3x10^1 4x10^1
    st = ["converged" if z < 40 else "stopped" for z in z0]
    reg = SimpleNamespace(plane=rng.normal(size=(40, 2)), plane_labels=("qt1(0)", "qt2(0)"),
                          status=st, z0=z0, theorem_radius=35.0, theorem_verdict="holds",
                          radius=lambda: (39.0, 40.0))  # fmt: skip
    fig = figure_roa(reg)
    assert overlaps(fig) == []
    fig.canvas.draw()
    bx = fig.axes[1]
    labels = [t for t in bx.get_xticklabels() if t.get_text() and t.get_visible()]
    xmin, xmax = bx.get_xlim()
    labels = [t for t in labels if xmin <= t.get_position()[0] <= xmax]
    assert labels and all("10^" not in t.get_text() and "times" not in t.get_text() for t in labels)
    boxes = [t.get_window_extent() for t in labels]
    for a, b in itertools.pairwise(boxes):
        assert a.x1 < b.x0  # no two tick labels touch
    plt.close(fig)


def test_a_large_heat_map_labels_every_kth_cell_and_a_small_one_every_cell():
    """40 x 50 cells: at most 16 x 20 labels, from the first cell, every k-th (labels that
    overlapped, and the drawing time they cost); a 3 x 3 grid keeps a label per cell."""
    from robotfb.explore.plots import CELL_TICKS_X, CELL_TICKS_Y

    kcs, dts = np.linspace(5, 50, 40), np.geomspace(1e-4, 1e-2, 50)
    rows = [{"gains.Kc": float(k), "simulation.dt": float(d), "status": "completed",
             "rms_abs_e_tail": 1e-3 / k} for k in kcs for d in dts]  # fmt: skip
    fig = figure_sweep(rows, ["gains.Kc", "simulation.dt"], "rms_abs_e_tail")
    ax = fig.axes[0]
    xs, ys = ax.get_xticks(), ax.get_yticks()
    assert 10 <= len(xs) <= CELL_TICKS_X and 10 <= len(ys) <= CELL_TICKS_Y
    assert list(xs) == list(range(0, 40, 3)) and list(ys) == list(range(0, 50, 3))
    assert ax.get_xticklabels()[1].get_text() == f"{kcs[3]:.3g}"
    assert ax.images[0].get_array().shape == (50, 40)  # every cell still drawn
    plt.close(fig)
    fig = figure_sweep(_rows(), ["gains.Kc", "simulation.dt"], "rms_abs_e_tail")
    assert [t.get_text() for t in fig.axes[0].get_xticklabels()] == ["5", "10", "20"]
    plt.close(fig)
