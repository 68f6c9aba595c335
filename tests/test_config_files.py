"""A resolved configuration is self-contained (robotfb.config_files): paths resolved once, at
load, and the URDF's text carried, so that a run needs no file system."""

from pathlib import Path

import numpy as np
import pytest

from robotfb.config import parse_config
from robotfb.config_files import robot_class, self_contained
from robotfb.errors import ConfigError
from robotfb.sim.build import build

EXAMPLE_URDF = Path(__file__).parent.parent / "examples" / "planar2.urdf"


def test_self_contained_resolves_the_path_and_carries_the_text(tmp_path, monkeypatch):
    (tmp_path / "arm.urdf").write_text(EXAMPLE_URDF.read_text())
    monkeypatch.chdir(tmp_path)
    data = self_contained({"robot": {"name": "urdf", "path": "arm.urdf"}})
    path = str(tmp_path / "arm.urdf")
    assert data["robot"]["path"] == path
    assert data["robot"]["urdf_file"] == (path, EXAMPLE_URDF.read_text())
    assert self_contained(data) == data  # idempotent, nothing read again
    # a carried text of another path (a sweep varying robot.path) is read again
    other = tmp_path / "other.urdf"
    other.write_text(EXAMPLE_URDF.read_text().replace("planar", "other", 1))
    moved = self_contained({"robot": {**data["robot"], "path": str(other)}})
    assert moved["robot"]["urdf_file"] == (str(other), other.read_text())
    # a stock robot's own file (example-robot-data) is found where the plugin is installed
    assert "urdf_file" not in self_contained({"robot": {"name": "ur5"}})["robot"]
    # planar2 has no file: nothing is added
    assert self_contained({"robot": {"name": "planar2"}}) == {"robot": {"name": "planar2"}}


def test_a_self_contained_run_needs_no_file(tmp_path):
    """The same run, bit for bit, once the file is gone (a worker on another file system)."""
    from robotfb import simulate
    from robotfb.config_toml import config_data

    arm = tmp_path / "arm.urdf"
    arm.write_text(EXAMPLE_URDF.read_text())
    cfg = parse_config(
        {"robot": {"name": "urdf", "path": str(arm)}, "simulation": {"duration": 0.2}}
    )
    assert cfg.robot.options["urdf_file"][0] == str(arm)
    assert "urdf_file" not in config_data(cfg)["robot"]  # robotfb config writes the path only
    with_file = simulate(cfg)
    arm.unlink()
    without = simulate(cfg)
    assert with_file.completed and without.completed
    assert np.array_equal(with_file.q, without.q) and np.array_equal(with_file.tau, without.tau)
    with pytest.raises(ConfigError, match="no such URDF file"):  # nothing carried: the file
        build(parse_config({"robot": {"name": "urdf", "path": str(arm)}}))


def test_robot_class_is_the_plugin_or_none():
    from robotfb.robots.planar2 import Planar2

    assert robot_class("planar2") is Planar2
    assert robot_class("no-such-robot") is None and robot_class(3) is None
