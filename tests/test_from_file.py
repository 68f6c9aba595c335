"""Paths from files (robotfb.trajectories.from_file): a C2 spline reproducing a cubic exactly,
derivatives against finite differences, and the refused files (one line, exit 2)."""

from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

import robotfb
from robotfb.cli import app
from robotfb.context import BuildContext
from robotfb.errors import ConfigError
from robotfb.trajectories.from_file import FileOptions, FileTrajectory, read_path

T = np.linspace(0.0, 3.0, 7)


def _poly(t, k=0):
    """A cubic per axis and its derivatives (closed form)."""
    c = np.array([[0.9, 0.02, -0.003, 0.0004], [0.6, -0.01, 0.002, -0.0005]])
    out = []
    for row in c:
        p = np.polynomial.Polynomial(row).deriv(k)
        out.append(p(t))
    return np.array(out)


def _csv(path, t, x, header=True):
    lines = ["t,x,y"] if header else []
    lines += [",".join(repr(float(v)) for v in (ti, *xi)) for ti, xi in zip(t, x.T, strict=True)]
    path.write_text("\n".join(lines) + "\n")
    return str(path)


def test_not_a_knot_spline_reproduces_a_cubic(tmp_path):
    f = _csv(tmp_path / "p.csv", T, _poly(T))
    tr = FileTrajectory(FileOptions(path=f, bc="not-a-knot"))
    ts = np.linspace(0.1, 2.9, 17)
    d = tr.derivatives(ts, 4)
    for k in range(4):
        assert np.allclose(d[k], _poly(ts, k), atol=1e-12), k
    assert np.array_equal(d[4], np.zeros((2, ts.size)))


def test_npz_clamped_rest_to_rest_and_finite_differences(tmp_path):
    x = np.array([[0.9, 0.6], [0.85, 0.62], [0.8, 0.55], [0.82, 0.5], [0.9, 0.6]])
    f = tmp_path / "p.npz"
    np.savez(f, t=np.array([0.0, 1.0, 2.5, 3.0, 4.0]), x=x)
    tr = FileTrajectory(FileOptions(path=str(f)), BuildContext(x0=np.array([0.9, 0.6])))
    # through the points, at rest at both ends and held outside the file's times
    assert np.allclose(tr.derivatives(np.array([0.0, 1.0, 2.5, 3.0, 4.0]), 0)[0], x.T)
    assert np.allclose(tr.derivatives(np.array([0.0, 4.0, 6.0]), 1)[1], 0.0)
    assert np.allclose(tr.derivatives(6.0, 0)[0], x[-1])
    # C2: derivatives against central differences, across the knots too
    ts, h = np.linspace(0.3, 3.7, 11), 1e-5
    d = tr.derivatives(ts, 3)
    for k in (1, 2):
        fd = (tr.derivatives(ts + h, k - 1)[k - 1] - tr.derivatives(ts - h, k - 1)[k - 1]) / (2 * h)
        assert np.allclose(d[k], fd, atol=1e-6), k
    # acceleration continuous at a knot (left and right limits agree)
    a = tr.derivatives(np.array([1.0 - 1e-9, 1.0 + 1e-9]), 2)[2]
    assert np.allclose(a[:, 0], a[:, 1], atol=1e-6)


def test_relative_and_pose_position_only(tmp_path):
    f = tmp_path / "p.npz"
    np.savez(f, t=T, x=np.column_stack([0.01 * T, 0 * T, -0.01 * T]))
    x0 = np.arange(6.0) / 10
    tr = FileTrajectory(FileOptions(path=str(f), relative=True), BuildContext(x0=x0))
    xe = tr.derivatives(3.0, 0)[0]
    assert np.allclose(xe[:3], x0[:3] + np.array([0.03, 0.0, -0.03])) and np.array_equal(
        xe[3:], x0[3:]
    )


@pytest.mark.parametrize(
    ("rows", "match"),
    [
        ("t,x,y\n0,1,1\n1,1,1\n", "has 2 points, at least 4"),
        ("0,1,1\n1,1,1\n1,1,1\n2,1,1\n", r"row 3: t = 1 s does not increase \(row 2"),
        ("0,1,1\n1,nan,1\n2,1,1\n3,1,1\n", "row 2: x1 is not finite"),
        ("0,1,1\n1,1\n2,1,1\n3,1,1\n", "line 2: has 2 columns, the first row 3"),
        ("0,1,1\n1,a,1\n", "line 2: not numbers"),
    ],
)
def test_bad_files_name_the_row(tmp_path, rows, match):
    f = tmp_path / "bad.csv"
    f.write_text(rows)
    with pytest.raises(ValueError, match="path: bad.csv: " + match):
        read_path(f)


def test_missing_file_and_array(tmp_path):
    with pytest.raises(ValueError, match="no such file"):
        read_path(tmp_path / "none.csv")
    f = tmp_path / "p.npz"
    np.savez(f, t=T)
    with pytest.raises(ValueError, match="has no array 'x'"):
        read_path(f)


def test_cli_refuses_bad_paths_in_one_line(tmp_path):
    bad = tmp_path / "back.csv"
    bad.write_text("0,0.9,0.6\n2,0.9,0.6\n1,0.9,0.6\n3,0.9,0.6\n")
    far = _csv(tmp_path / "far.csv", T, np.vstack([1.5 + 0 * T, 0.2 + 0 * T]))
    runner = CliRunner()
    for path, match in ((bad, "does not increase"), (far, "leaves the workspace")):
        args = ["simulate", "--duration", "0.01", "--set", "trajectory.name=file"]
        res = runner.invoke(app, [*args, "--set", f"trajectory.path={path}"])
        assert res.exit_code == 2, res.output
        lines = [ln for ln in res.output.strip().splitlines() if ln.strip()]
        assert len(lines) == 1 and match in res.output and "Traceback" not in res.output


def test_config_file_path_is_relative_to_its_folder(tmp_path):
    sub = tmp_path / "cfg"
    sub.mkdir()
    _csv(sub / "p.csv", T, np.vstack([0.95 + 0.005 * T, 0.65 + 0 * T]))
    toml = sub / "run.toml"
    toml.write_text('[trajectory]\nname = "file"\npath = "p.csv"\n[simulation]\nduration = 0.5\n')
    r = robotfb.simulate(str(toml))
    assert r.completed and r.xd[-1, 0] == pytest.approx(0.95 + 0.0025, abs=1e-3)
    toml.write_text('[trajectory]\nname = "file"\npath = "nothere.csv"\n')
    with pytest.raises(ConfigError, match=r"\[trajectory\] file: path: nothere.csv: no such file"):
        robotfb.simulate(str(toml))


def test_a_carried_file_runs_without_the_file(tmp_path):
    """carry(): the task carries (path, SHA-256, content); the run after the file moved away
    is the run from the file, bit for bit; tampered content is refused by its digest."""
    import base64
    import hashlib

    from robotfb.explore.runner import run_rows
    from robotfb.trajectories.from_file import CARRY, carry

    path = _csv(tmp_path / "p.csv", T, np.vstack([0.95 + 0.005 * T, 0.65 + 0 * T]))
    data = {"trajectory": {"name": "file", "path": path}, "simulation": {"duration": 0.3}}
    carried = carry(data)
    assert CARRY not in data["trajectory"]  # not modified
    p, digest, content = carried["trajectory"][CARRY]
    raw = open(path, "rb").read()
    assert p == path and digest == hashlib.sha256(raw).hexdigest()
    assert base64.b64decode(content) == raw and carry(carried) is carried  # idempotent
    before, _ = run_rows([(0, data)])
    (tmp_path / "p.csv").rename(tmp_path / "moved.csv")
    after, _ = run_rows([(0, carried)])
    timing = {"wall_time", "real_time_factor"}
    assert after[0]["status"] == "completed"
    assert {k: repr(v) for k, v in after[0].items() if k not in timing} == {
        k: repr(v) for k, v in before[0].items() if k not in timing
    }
    gone, _ = run_rows([(0, data)])  # not carried: the moved file is missing
    assert gone[0]["status"] == "refused" and "no such file" in gone[0]["message"]
    bad = (p, digest, base64.b64encode(raw.replace(b"0.65", b"0.66")).decode())
    with pytest.raises(ValueError, match="does not match its SHA-256 digest"):
        read_path(path, bad)
    assert carry({"trajectory": {"name": "paper"}}) == {"trajectory": {"name": "paper"}}


def test_huge_inputs_are_refused_before_they_are_allocated(tmp_path, monkeypatch):
    """An NPZ whose header declares more than MAX_POINTS points, and a CSV with more rows or
    columns than the limits, are refused with the limit (bounded memory)."""
    import robotfb.trajectories.from_file as ff

    f = tmp_path / "big.npz"
    np.savez_compressed(f, t=np.arange(2_000_001.0), x=np.zeros((2_000_001, 1)))
    with pytest.raises(ValueError, match="array 't' has 2,000,001 elements, at most 1,000,000"):
        read_path(f)
    monkeypatch.setattr(ff, "MAX_POINTS", 5)
    rows = _csv(tmp_path / "rows.csv", np.arange(6.0), np.zeros((2, 6)))
    with pytest.raises(ValueError, match="more than 5 points"):
        read_path(rows)
    wide = tmp_path / "wide.csv"
    wide.write_text(",".join(["0"] * 40) + "\n")
    with pytest.raises(ValueError, match="line 1: more than 16 position columns"):
        read_path(wide)
