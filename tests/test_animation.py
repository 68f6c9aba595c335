"""The 3-D view's page: frames at the display rate, transforms that place the robot where its
kinematics say, a self-contained file, and `robotfb animate` / `simulate --animate`."""

import base64
import re

import numpy as np
import pytest
from typer.testing import CliRunner

from robotfb import simulate
from robotfb.cli import app
from robotfb.view.animation import build, frame_indices, html

runner = CliRunner()


@pytest.fixture(scope="module")
def run():
    return simulate({"simulation": {"duration": 1.0}})


def test_frames_at_the_display_rate():
    t = np.arange(0, 1001) * 1e-3  # 1 s at 1 kHz
    idx = frame_indices(t, 50.0)
    assert idx.size == 51 and np.all(np.diff(idx) == 20) and idx[-1] == 1000
    coarse = np.arange(0, 11) * 0.1  # slower than the display rate: every sample
    assert np.array_equal(frame_indices(coarse, 50.0), np.arange(11))


def test_transforms_follow_the_kinematics(run):
    c = build(run)
    n = len(c["times"])
    assert n == 51 and len(c["paths"]) >= 5
    T = np.frombuffer(base64.b64decode(c["poses"]), np.float32).reshape(n, len(c["paths"]), 12)
    k = c["paths"].index(next(p for p in c["paths"] if p.endswith("joint_2")))
    idx = frame_indices(run.t)
    q1 = run.q[idx, 0]
    l1 = 0.6  # planar2's default link 1
    # the second joint sits at l1 (cos q1, 0, sin q1): entries 9-11 are the translation
    assert np.allclose(T[:, k, 9:12], np.c_[l1 * np.cos(q1), 0 * q1, l1 * np.sin(q1)], atol=1e-6)
    marker = c["paths"].index(c["paths"][-1])
    assert np.allclose(T[:, marker, [9, 11]], run.xd[idx], atol=1e-6)  # xd(t) in the x-z plane


def test_page_is_self_contained(run):
    page = html(run)
    assert "<script src" not in page and "<link" not in page
    assert not re.search(r"""(src|href)\s*=\s*["']?https?:""", page)
    assert 'id="slider"' in page and "51 frames at 50 frames/s" in page


def test_animate_command_and_simulate_animate(tmp_path):
    npz, out = tmp_path / "r.npz", tmp_path / "r.html"
    r = runner.invoke(app, ["simulate", "--duration", "0.5", "--save", str(npz), "-q",
                            "--animate", str(tmp_path / "s.html")])  # fmt: skip
    assert r.exit_code == 0, r.output
    assert (tmp_path / "s.html").stat().st_size > 100_000
    r = runner.invoke(app, ["animate", str(npz), "-o", str(out), "--fps", "25"])
    assert r.exit_code == 0, r.output
    size = out.stat().st_size
    assert f"wrote {out} ({size / 1e6:.1f} MB)" in r.stdout
    assert "14 frames at 25 frames/s" in out.read_text()  # 0, 0.04, ..., 0.48 and 0.5
    bad = runner.invoke(app, ["animate", str(npz), "-o", str(tmp_path / "r.png")])
    assert bad.exit_code == 2 and "--out" in bad.stderr and ".html" in bad.stderr
    none = runner.invoke(app, ["animate", str(tmp_path / "no.npz"), "-o", str(out)])
    assert none.exit_code == 2 and "no such saved run" in none.stderr
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip")
    r = runner.invoke(app, ["animate", str(junk), "-o", str(out)])
    assert r.exit_code == 2 and "not a saved run" in r.stderr and "Traceback" not in r.output
