"""Figures: the formats by suffix, --dpi, titles and task labels, the transient inset, the
compare figure, and `robotfb plot` of a saved run."""

import struct

import matplotlib
import numpy as np
import pytest
from typer.testing import CliRunner

from robotfb import simulate
from robotfb.analysis.compare import compare, plot_compare
from robotfb.cli import app
from robotfb.config import parse_config
from robotfb.plots import _zoomed, plot_run, task_labels, title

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


def test_transient_inset_keeps_the_rest_visible():
    import matplotlib.pyplot as plt

    t = np.linspace(0, 60, 6001)
    y = (np.exp(-20 * t) * 169 + np.sin(t))[:, None]  # a 169 spike at t = 0 on a unit signal
    fig, ax = plt.subplots()
    _zoomed(ax, t, y, ["tau1"], "N m")
    lo, hi = ax.get_ylim()
    assert hi < 2 and lo > -2  # the main axes show the unit signal
    assert len(ax.child_axes) == 1  # the inset holds the spike
    assert ax.child_axes[0].get_ylim()[1] > 150
    plt.close(fig)


def test_compare_plot_with_exact_and_seeds(tmp_path):
    cfg = parse_config({"simulation": {"duration": 0.5}, "sensing": {"noise_std": 1e-5}})
    rows = compare(cfg, ["exact"], seeds=2)
    assert rows[0].band.count == 2
    with matplotlib.rc_context({"svg.fonttype": "none"}):  # text kept as text in the SVG
        out = plot_compare(rows, str(tmp_path / "c.svg"))
    text = open(out).read()
    # the exact observer's zero velocity error is named, not drawn at a floor
    assert "exact (0 on this axis: not drawn)" in text
    assert "mean over 2 seeds, band: min to max" in text


def test_plot_command_replots_a_saved_run(tmp_path):
    npz, fig = tmp_path / "r.npz", tmp_path / "again.png"
    r = runner.invoke(app, ["simulate", "--duration", "0.5", "--save", str(npz), "-q"])
    assert r.exit_code == 0
    r = runner.invoke(app, ["plot", str(npz), "--plot", str(fig), "--dpi", "40"])
    assert r.exit_code == 0, r.output
    assert png_size(fig)[0] > 100
    bad = runner.invoke(app, ["plot", str(tmp_path / "none.npz"), "--plot", str(fig)])
    assert bad.exit_code == 2 and "no such saved run" in bad.stderr
