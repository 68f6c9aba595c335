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


def test_theorem_gains_satisfy_the_conditions():
    r = runner.invoke(
        app, ["check-gains", str(EXAMPLES / "theorem_gains.toml"), "--samples", "300"]
    )
    assert r.exit_code == 0, r.stdout
    assert "every condition holds" in r.stdout


def test_theorem_gains_converge_at_1_mhz_briefly():
    from robotfb import simulate

    cfg = load_config(EXAMPLES / "theorem_gains.toml", overrides={"simulation": {"duration": 0.3}})
    r = simulate(cfg)
    assert r.completed and r.settings["engine"] == "fast (compiled)"
    # the observer locks on at once: measured 4.7e-6 rad and 1.2e-3 rad/s while the joints
    # reach 3.3 rad/s under the 400 N m start
    assert abs(r.q - r.qh).max() < 1e-5
    assert abs(r.dqh - r.dq).max() < 5e-3 < 1 < abs(r.dq).max()
    assert abs(r.tau).max() > 300
