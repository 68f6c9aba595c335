"""Configuration: defaults, overrides, and invalid configurations with their exact messages."""

import pytest

from robotfb.config import RunConfig, deep_merge, load_config, parse_config
from robotfb.errors import ConfigError, RobotfbError
from robotfb.sim.build import build

INVALID = [
    ("[gains]\nKo1 = -3\n", "[gains -> Ko1] must be > 0 (got -3)"),
    ("[gains]\nalpha = 0\n", "[gains -> alpha] must be > 0 (got 0)"),
    ("[gains]\nKo3 = [5, -1]\n", "[gains -> Ko3] must be > 0 (got [5, -1])"),
    ('[gains]\nKc = "ten"\n', "[gains -> Kc] must be a number (got 'ten')"),
    (
        "[gains]\nKo2 = 10\n",
        "[gains -> Ko2] must equal alpha (Ko1 - alpha I) = 39 (the relation "
        "the observer analysis (42) relies on; got 10); omit Ko2 to derive it",
    ),
    (
        "[gains]\nKo2 = [39, 30]\n",
        "[gains -> Ko2] must equal alpha (Ko1 - alpha I) = 39 (the "
        "relation the observer analysis (42) relies on; got [39, 30]); omit Ko2 to derive it",
    ),
    (
        "[gains]\nKo1 = [40, 40, 40]\n",
        "[gains -> Ko1] has 3 values but robot 'planar2' has 2 joints",
    ),
    ("[gains]\nfoo = 1\n", "[gains -> foo] is not a known setting"),
    ("[simulation]\ndt = -0.001\n", "[simulation -> dt] must be > 0 (got -0.001)"),
    (
        "[simulation]\ndt = 2\nduration = 1\n",
        "[simulation] dt (2 s) must not exceed duration (1 s)",
    ),
    (
        '[simulation]\nintegrator = "rk45"\n',
        "[simulation -> integrator] must be 'rk4' or 'euler' (got 'rk45')",
    ),
    ("[simulation]\nsubsteps = 0\n", "[simulation -> substeps] must be >= 1 (got 0)"),
    ("[simulation]\nsubsteps = 1.5\n", "[simulation -> substeps] must be a whole number (got 1.5)"),
    (
        '[robot]\nname = "planr2"\n',
        "[robot -> name] unknown robot 'planr2'; did you mean 'planar2'",
    ),
    ("[robot]\nl1 = -1\n", "[robot -> l1] must be > 0 (got -1)"),
    ("[robot]\nlength = 1\n", "[robot -> length] is not a known setting"),
    ("[initial]\nq0 = [0.4]\n", "[initial -> q0] has 1 value but robot 'planar2' has 2 joints"),
    (
        "[initial]\ndq0 = [0, 0, 0]\n",
        "[initial -> dq0] has 3 values but robot 'planar2' has 2 joints",
    ),
    ('[initial]\nq0 = "up"\n', "[initial -> q0] must be a list of numbers (got 'up')"),
    (
        '[observer]\ndiscretization = "rk4"\n',
        "[observer -> discretization] must be 'implicit', 'euler' or 'zoh' (got 'rk4')",
    ),
    (
        '[initial]\nobserver_init = "at-rest"\nqh0 = 0.1\n',
        '[initial] qh0 cannot be given with observer_init = "at-rest" (which sets them)',
    ),
    ("[foo]\nx = 1\n", "[foo] is not a known setting"),
    ("gains = 5\n", "[gains] must be a table (got 5)"),
    ("[stop]\nmax_condition = 1\n", "[stop -> max_condition] must be > 1 (got 1)"),
    (
        "[trajectory]\namplitude = [0.1]\n",
        "[trajectory] center, amplitude, omega and phase must have the same length",
    ),
    (
        "[trajectory]\ncenter = [0, 0, 0]\namplitude = [1, 1, 1]\nomega = [1, 1, 1]\n"
        "phase = [0, 0, 0]\n",
        "[trajectory] 'paper' has 3 task coordinates, robot 'planar2' has 2",
    ),
    (
        '[observer]\nname = "kalmn"\n',
        "[observer -> name] unknown observer 'kalmn'; did you mean 'kalman'? (available: ",
    ),
]


@pytest.mark.parametrize(("text", "message"), INVALID)
def test_invalid_configuration_message(tmp_path, text, message):
    p = tmp_path / "cfg.toml"
    p.write_text(text)
    with pytest.raises(RobotfbError) as info:
        build(load_config(p), str(p))
    assert str(info.value).startswith(f"{p}: {message}")
    assert "\n" not in str(info.value)  # one line


def test_malformed_toml_reports_line_and_column(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[simulation]\ndt = 0.001\n[gains\nKo1 = 3\n")
    with pytest.raises(ConfigError, match=r"bad.toml: malformed TOML: .*\(at line 3, column 7\)"):
        load_config(p)


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="no such configuration file"):
        load_config(tmp_path / "nope.toml")


def test_defaults_are_the_paper():
    cfg = RunConfig()
    assert (cfg.robot.name, cfg.trajectory.name, cfg.observer.name) == (
        "planar2",
        "paper",
        "model-free",
    )
    s = build(cfg)
    assert s.blocks.gains.alpha == 1.0
    assert s.blocks.gains.Ko1.tolist() == [40.0, 40.0] and s.blocks.gains.Ko2.tolist() == [
        39.0,
        39.0,
    ]
    assert s.initial.q0.tolist() == [0.4, 0.4] and s.initial.qh0.tolist() == [0.0, 0.0]


def test_paper_example_equals_defaults():
    from pathlib import Path

    ex = build(load_config(Path(__file__).parent.parent / "examples" / "paper.toml"))
    de = build(RunConfig())
    for k in ("alpha",):
        assert getattr(ex.blocks.gains, k) == getattr(de.blocks.gains, k)
    for k in ("Ko1", "Ko2", "Ko3", "Kc"):
        assert getattr(ex.blocks.gains, k).tolist() == getattr(de.blocks.gains, k).tolist()
    assert ex.initial.q0.tolist() == de.initial.q0.tolist()
    assert ex.blocks.plant.describe() == de.blocks.plant.describe()
    assert ex.blocks.trajectory.describe() == de.blocks.trajectory.describe()


def test_consistent_ko2_accepted_and_vector_gains():
    s = build(load_config(overrides={"gains": {"Ko1": [40, 30], "Ko2": [39, 29]}}))
    assert s.blocks.gains.Ko2.tolist() == [39.0, 29.0]


def test_at_rest_init():
    s = build(load_config(overrides={"initial": {"observer_init": "at-rest"}}))
    assert s.initial.qh0.tolist() == [0.4, 0.4]
    assert s.initial.y0.tolist() == [-4.0, -4.0]  # y0 = -Kc q0 so that qh'(0) = 0


def test_deep_merge():
    assert deep_merge({"a": {"b": 1, "c": 2}}, {"a": {"b": 3}}) == {"a": {"b": 3, "c": 2}}


def test_derived_ko2_must_be_positive():
    with pytest.raises(ConfigError, match=r"Ko1 = 1 must exceed alpha = 1: the derived Ko2"):
        parse_config({"gains": {"Ko1": 1.0}})
    assert parse_config({"gains": {"Ko1": 1.5}}).gains.Ko2 is None  # 0.5 > 0: fine


def test_huge_values_are_cut():
    with pytest.raises(ConfigError) as exc:
        parse_config({"simulation": {"integrator": "x" * 10000}})
    assert len(str(exc.value)) < 300 and "more characters" in str(exc.value)
