"""The shipped examples are valid and do what their comments say."""

from pathlib import Path

import pytest
from typer.testing import CliRunner

from robotfb.cli import app
from robotfb.config import load_config
from robotfb.sim.build import build

EXAMPLES = Path(__file__).parent.parent / "examples"
runner = CliRunner()


@pytest.mark.parametrize("name", sorted(p.name for p in EXAMPLES.glob("*.toml")))
def test_example_builds(name):
    s = build(load_config(EXAMPLES / name))
    assert s.n >= 2


def test_theorem_gains_pass_the_certified_check():
    r = runner.invoke(
        app,
        [
            "check-gains",
            str(EXAMPLES / "theorem_gains.toml"),
            "--json",
            "--effort",
            "0.3",
            "--no-sensitivity",
        ],
    )
    assert r.exit_code == 0, r.stdout
    import json

    data = json.loads(r.stdout)
    assert data["verdict"] == "pass" and data["method"] == "certified"
    assert data["region"]["contains_q0"] is True
