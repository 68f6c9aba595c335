"""Figures: the formats by suffix, --dpi, titles and task labels, the transient on its own
axes, log limits, thinning, every figure type with no legend over data, the compare figure,
and `robotfb plot` of a saved run."""

import struct

import matplotlib
import numpy as np
import pytest
from typer.testing import CliRunner

from robotfb import simulate
from robotfb.analysis.compare import compare, plot_compare
from robotfb.cli import app
from robotfb.config import parse_config
from robotfb.plots import (
    _log_limits,
    _signal,
    figure_compare,
    figure_metric_bars,
    figure_run,
    moving_rms,
    plot_run,
    sparse_minor,
    task_labels,
    thin,
    title,
)
from robotfb.view.overlap import overlaps

matplotlib.use("Agg")
runner = CliRunner()


@pytest.fixture(scope="module")
def run():
    return simulate({"simulation": {"duration": 3.0}})


def png_size(path):
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", head[16:24])


def test_formats_by_suffix_and_dpi(run, tmp_path):
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    plot_run(run, a, dpi=50)
    plot_run(run, b, dpi=100)
    wa, ha = png_size(a)
    wb, hb = png_size(b)
    assert wb == pytest.approx(2 * wa, abs=2) and hb == pytest.approx(2 * ha, abs=2)
    svg = plot_run(run, tmp_path / "f.svg")
    text = svg.read_text()
    assert text.lstrip().startswith("<?xml") and "<svg" in text
    pdf = plot_run(run, tmp_path / "f.pdf")
    assert pdf.read_bytes()[:5] == b"%PDF-"
    with pytest.raises(ValueError, match=r"\.png, \.svg or \.pdf"):
        plot_run(run, tmp_path / "f.jpg")


def test_title_and_task_labels(run):
    assert title(run) == "robot planar2, observer model-free, dt = 0.001 s, trajectory paper"
    assert task_labels(run) == ["x1", "x2"]
    pose = simulate(
        {
            "robot": {"name": "urdf", "path": "tests/data/iiwa7_nomesh.urdf"},
            "simulation": {"duration": 0.05},
        }
    )
    assert task_labels(pose) == ["x", "y", "z", "rx", "ry", "rz"]


@pytest.fixture(scope="module")
def pose_run():
    return simulate(
        {
            "robot": {"name": "urdf", "path": "tests/data/iiwa7_nomesh.urdf"},
            "simulation": {"duration": 0.3},
        }
    )


def test_transient_gets_its_own_axes_and_the_rest_its_scale():
    import matplotlib.pyplot as plt

    t = np.linspace(0, 60, 6001)
    y = (np.exp(-20 * t) * 169 + np.sin(t))[:, None]  # a 169 spike at t = 0 on a unit signal
    fig = plt.figure()
    early, late = _signal(fig, fig.add_gridspec(1, 1)[0], t, y, ["tau1"], "Fig. 4", "tau [N m]")
    assert early.get_ylim()[1] > 150  # the spike at full scale
    lo, hi = late.get_ylim()
    assert hi < 2 and lo > -2 and late.get_xlim()[0] == pytest.approx(2.0)
    (one,) = _signal(fig, fig.add_gridspec(1, 1)[0], t, np.sin(t)[:, None], ["s"], "s", "s")
    assert one.get_xlim()[0] < 0.1  # no spike: one axes over the whole run
    plt.close(fig)


def test_log_limits_ignore_exact_zeros_and_the_first_instants():
    import matplotlib.pyplot as plt

    t = np.linspace(0, 10, 10001)
    y = np.where(t > 0, 1e-3 * (1 - np.exp(-50 * t)), 0.0)  # e(0) = 0, then 1e-3
    fig, ax = plt.subplots()
    ax.semilogy(t, y)
    _log_limits(ax, t, [y])
    assert ax.get_ylim()[0] > 1e-5  # not 1e-11 (the first samples) nor 0
    plt.close(fig)


@pytest.mark.parametrize(
    ("lo", "subs"), [(1e-8, [2.0, 5.0]), (1e-2, [2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0])]
)
def test_minor_ticks_of_a_wide_log_axis_at_2_and_5_only(lo, subs):
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    ax.semilogy([0, 1], [lo, 1.0])
    ax.set_ylim(lo, 1.0)
    sparse_minor(ax)
    fig.canvas.draw()
    minor = ax.yaxis.get_minorticklocs()
    minor = minor[(minor > lo) & (minor < 1.0)]
    mantissa = sorted({round(float(m / 10 ** np.floor(np.log10(m) + 1e-12)), 6) for m in minor})
    assert mantissa == subs
    plt.close(fig)


def test_thin_keeps_every_peak():
    t = np.linspace(0, 1, 100001)
    y = np.sin(40 * t)
    y[54321] = 7.0  # one spike
    tt, yy = thin(t, y, n=2000)
    assert tt.size <= 2100 and yy.max() == 7.0 and yy.min() == pytest.approx(y.min(), abs=1e-3)
    assert np.all(np.diff(tt) > 0)


def test_moving_rms_of_noise_is_its_std():
    rng = np.random.default_rng(0)
    t = np.linspace(0, 10, 100001)
    tm, r = moving_rms(t, 0.3 * rng.standard_normal(t.size))
    assert tm.size < 300 and np.allclose(r, 0.3, rtol=0.1)


def test_run_figures_keep_legends_off_the_data(run, pose_run):
    import matplotlib.pyplot as plt

    for res in (run, pose_run):
        fig = figure_run(res)
        assert overlaps(fig) == []
        titles = [a.get_title() for a in fig.axes]
        assert "velocity estimation error, log axis" in titles
        plt.close(fig)
    fig = figure_run(pose_run)
    labels = [a.get_ylabel() for a in fig.axes]
    assert "e [rad]" in labels and "e [m]" in labels  # orientation apart from position
    plt.close(fig)


def test_metric_bars_keep_labels_apart():
    import matplotlib.pyplot as plt

    summaries = [
        {"observer": "model-free", "seeds": 2, "final_abs_e": 3e-5, "rms_velocity_error": 1.1},
        {"observer": "exact", "seeds": 2, "final_abs_e": 2e-5, "rms_velocity_error": 0.0},
    ]
    runs = {"model-free": [{"final_abs_e": 2e-5}, {"final_abs_e": 4e-5}]}
    fig = figure_metric_bars(summaries, runs, ["final_abs_e", "rms_velocity_error"])
    assert overlaps(fig) == []
    texts = [t.get_text() for a in fig.axes for t in a.texts]
    assert "0 or not run" in texts  # exact's zero velocity error is named, not drawn
    assert fig.axes[0].get_title() == "final |e| [m]"
    plt.close(fig)


def test_compare_plot_with_exact_and_seeds(tmp_path):
    cfg = parse_config({"simulation": {"duration": 0.5}, "sensing": {"noise_std": 1e-5}})
    rows = compare(cfg, ["exact"], seeds=2)
    assert len(rows[0].band) == 2
    with matplotlib.rc_context({"svg.fonttype": "none"}):  # text kept as text in the SVG
        out = plot_compare(rows, str(tmp_path / "c.svg"))
    text = open(out).read()
    # the exact observer's zero velocity error is named, not drawn at a floor, on that axis
    assert text.count("exact: exactly 0, not drawn on a log axis") == 1
    assert "mean over 2 seeds, band: min to max" in text
    assert "Observers on robot planar2" in text  # a title
    import matplotlib.pyplot as plt

    fig = figure_compare(rows)
    assert overlaps(fig) == []
    legends = [a.get_legend() for a in fig.axes]
    assert all(lg is not None for lg in legends)
    task_labels_ = [t.get_text() for t in legends[0].get_texts()]
    assert "exact" in task_labels_  # drawn on the task-error axis
    plt.close(fig)


def test_plot_command_replots_a_saved_run(tmp_path):
    npz, fig = tmp_path / "r.npz", tmp_path / "again.png"
    r = runner.invoke(app, ["simulate", "--duration", "0.5", "--save", str(npz), "-q"])
    assert r.exit_code == 0
    r = runner.invoke(app, ["plot", str(npz), "--plot", str(fig), "--dpi", "40"])
    assert r.exit_code == 0, r.output
    assert png_size(fig)[0] > 100
    bad = runner.invoke(app, ["plot", str(tmp_path / "none.npz"), "--plot", str(fig)])
    assert bad.exit_code == 2 and "no such saved run" in bad.stderr


def test_metric_bar_tick_labels_do_not_touch():
    import itertools

    import matplotlib.pyplot as plt

    summaries = [{"observer": f"o{i}", "seeds": 1, "final_abs_e": v, "tau_tv_per_s": 10 * v / 1e-5}
                 for i, v in enumerate([2e-5, 7e-5, 1.3e-4, 7e-4])]  # fmt: skip
    fig = figure_metric_bars(summaries, {}, ["final_abs_e", "tau_tv_per_s"])
    fig.set_size_inches(6, 3)  # narrow panels, as in a report
    fig.canvas.draw()
    for ax in fig.axes:
        xmin, xmax = ax.get_xlim()
        labels = [t for t in ax.get_xticklabels() if t.get_text()]
        labels = [t for t in labels if xmin <= t.get_position()[0] <= xmax]
        boxes = sorted((t.get_window_extent() for t in labels), key=lambda b: b.x0)
        assert boxes and all(a.x1 < b.x0 for a, b in itertools.pairwise(boxes))
    plt.close(fig)


def test_compare_band_equals_the_stacked_mean_min_max():
    """The seed-by-seed band (memory flat in the seeds) equals mean/min/max of every seed's
    smoothed curve stacked on the shortest grid (a stopped seed is shorter)."""
    from robotfb.analysis.compare import Band
    from robotfb.plots import moving_rms

    rng = np.random.default_rng(4)
    lengths = [2000, 2000, 1500, 2000]
    band = Band()
    raw = []
    for n in lengths:
        t = np.arange(n) * 1e-3
        e, ev = rng.random(n), rng.random(n) * 3
        band.add(t, e, ev)
        raw.append((t, e, ev))
    assert len(band) == 4
    for i in (0, 1):
        smooth = [moving_rms(t, c[1 + i]) for c in raw for t in [c[0]]]
        m = min(s[0].size for s in smooth)
        ys = np.array([s[1][:m] for s in smooth])
        t, mean, lo, hi = band.curve(i)
        assert np.array_equal(t, smooth[0][0][:m])
        assert np.allclose(mean, ys.mean(axis=0), rtol=1e-14, atol=0)
        assert np.array_equal(lo, ys.min(axis=0)) and np.array_equal(hi, ys.max(axis=0))


def test_save_lays_out_once_and_gives_the_pixels_of_matplotlibs_two_pass_savefig(run, tmp_path):
    """robotfb.plots.save runs the constrained layout once and draws once; the PNG's pixels
    equal those of matplotlib's own savefig (layout pass, then draw) of the same figure, for
    the run figure and a figure with a colour bar (the heat map)."""
    import matplotlib.image
    import matplotlib.pyplot as plt

    from robotfb.explore.plots import figure_sweep
    from robotfb.plots import save

    rows = [{"gains.Kc": k, "simulation.dt": d, "status": "completed", "rms_abs_e_tail": k * d}
            for k in (1.0, 2.0, 3.0) for d in (0.1, 0.2)]  # fmt: skip
    makers = [lambda: figure_run(run), lambda: figure_sweep(rows, ["gains.Kc", "simulation.dt"],
                                                            "rms_abs_e_tail")]  # fmt: skip
    for k, make in enumerate(makers):
        ours, theirs = tmp_path / f"a{k}.png", tmp_path / f"b{k}.png"
        fig = make()
        assert fig.get_layout_engine() is not None
        save(fig, ours, dpi=60)
        fig = make()
        fig.savefig(theirs, dpi=60)
        plt.close(fig)
        a, b = matplotlib.image.imread(ours), matplotlib.image.imread(theirs)
        assert a.shape == b.shape and a.shape[1] > 300
        np.testing.assert_array_equal(a, b)
