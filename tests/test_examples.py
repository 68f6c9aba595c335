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


def test_theorem_gains_hold_every_condition_but_invariance_is_not_certified():
    """Every condition holds with the certified upper bounds, but the start's sublevel set of V
    is not certified inside the region (issue 26): INCONCLUSIVE, exit 3, the reason named."""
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
    assert r.exit_code == 3, r.stdout
    import json

    data = json.loads(r.stdout)
    assert data["verdict"] == "inconclusive" and data["method"] == "certified"
    assert all(c["status"] == "holds" for c in data["conditions"])
    assert data["region"]["contains_q0"] is True
    assert data["region"]["invariance_certified"] is False
    assert any("invariance" in x for x in data["reasons"])
