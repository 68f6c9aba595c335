"""Reading configuration files (robotfb.tomlfile)."""

import os

import pytest

from robotfb.errors import ConfigError
from robotfb.tomlfile import read_toml


def test_read_toml_refuses_a_fifo_without_blocking(tmp_path):
    p = tmp_path / "pipe.toml"
    os.mkfifo(p)
    with pytest.raises(ConfigError, match="is not a regular file"):
        read_toml(p)


def test_read_toml_accepts_a_bom_and_resolves_paths(tmp_path):
    p = tmp_path / "sub" / "cfg.toml"
    p.parent.mkdir()
    p.write_bytes(
        b'\xef\xbb\xbf[robot]\nname = "urdf"\npath = "../arm.urdf"\n[model]\npath = "/a.urdf"\n'
    )
    data = read_toml(p)
    assert data["robot"]["path"] == str(tmp_path / "sub" / ".." / "arm.urdf")
    assert data["model"]["path"] == "/a.urdf"  # absolute paths are kept


def test_read_toml_refuses_a_directory_and_other_encodings(tmp_path):
    with pytest.raises(ConfigError, match="is a directory"):
        read_toml(tmp_path)
    p = tmp_path / "cfg.toml"
    p.write_bytes("[simulation]\nduration = 1.0\n".encode("utf-16"))
    with pytest.raises(ConfigError, match="not UTF-8 text"):
        read_toml(p)
