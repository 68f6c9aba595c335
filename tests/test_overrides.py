"""The one configuration path: flags are dotted keys, file < flags < --set, origins recorded once
and named by the errors (robotfb.cli.overrides, robotfb.origins.where)."""

import pytest
from typer.testing import CliRunner

from robotfb.cli import app
from robotfb.cli.common import SCENARIO_OPTIONS, Scenario
from robotfb.cli.overrides import FLAG_KEYS, Given, given, layer
from robotfb.config import parse_config
from robotfb.errors import ConfigError, RobotfbError
from robotfb.origins import Origins, where


def test_every_scenario_flag_is_a_dotted_key():
    items = given({"dt": 0.002, "noise": 1e-4, "q0": "0.1, 0.2", "observer": "kalman"})
    assert {g.key: (g.value, g.origin) for g in items} == {
        ("observer", "name"): ("kalman", "--observer"),
        ("simulation", "dt"): (0.002, "--dt"),
        ("sensing", "noise_std"): (1e-4, "--noise"),
        ("initial", "q0"): ([0.1, 0.2], "--q0"),
    }
    robot = given({"robot": "urdf:arm.urdf"})
    assert [(g.key, g.value) for g in robot] == [
        (("robot", "name"), "urdf"),
        (("robot", "path"), "arm.urdf"),
    ]
    # every option of Scenario but --config and --set is in the table
    assert set(SCENARIO_OPTIONS) - {"config", "sets"} == set(FLAG_KEYS)


def test_precedence_file_then_flags_then_set_and_the_origin_of_each_value():
    data = {"simulation": {"dt": 0.01, "duration": 2.0}, "gains": {"Kc": 3}}
    items = given({"dt": 0.005}, ["simulation.dt=0.004", "gains.Ko1=50"])
    merged, origins = layer(data, "run.toml", items)
    assert merged["simulation"] == {"dt": 0.004, "duration": 2.0}
    assert merged["gains"] == {"Kc": 3, "Ko1": 50}
    assert origins == "run.toml"  # a str: the file's name
    assert origins.given == {("simulation", "dt"): "--set simulation.dt=0.004",
                             ("gains", "Ko1"): "--set gains.Ko1=50"}  # fmt: skip
    assert data == {"simulation": {"dt": 0.01, "duration": 2.0}, "gains": {"Kc": 3}}  # untouched


def test_a_flag_naming_another_plugin_replaces_its_section_the_same_keeps_it():
    data = {"observer": {"name": "high-gain", "eps": 0.02}}
    other, _ = layer(data, None, given({"observer": "kalman"}))
    same, _ = layer(data, None, given({"observer": "high-gain"}))
    by_set, _ = layer(data, None, given({}, ["observer.name=kalman"]))
    assert other["observer"] == {"name": "kalman"}
    assert same["observer"] == {"name": "high-gain", "eps": 0.02}
    assert by_set["observer"] == {"name": "kalman", "eps": 0.02}  # --set sets its key only


def test_where_names_the_flag_the_set_or_the_file_and_field():
    o = Origins("run.toml", {("simulation", "dt"): "--dt", ("gains",): "--set gains={Kc=-1}"})
    assert where(o, ("simulation", "dt"), flag_colon=False) == "--dt"
    assert where(o, "simulation -> dt") == "--dt:"
    assert where(o, ("gains", "Kc")) == "--set gains={Kc=-1}: [gains -> Kc]"  # a section above
    assert where(o, ("simulation", "duration")) == "run.toml: [simulation -> duration]"
    assert where(None, ("stop", "state_bound")) == "[stop -> state_bound]"
    import pickle

    back = pickle.loads(pickle.dumps(o))
    assert back == "run.toml" and back.given == o.given  # it travels to workers


@pytest.mark.parametrize(
    ("flags", "sets", "text"),
    [
        ({"dt": -1.0}, [], "--dt must be > 0 (got -1.0)"),
        (
            {"dt": 0.5},
            ["simulation.dt=-2"],
            "--set simulation.dt=-2: [simulation -> dt] must be > 0",
        ),
        ({"counts": 4096}, ["gains={Ko1=-3}"], "--set gains={Ko1=-3}: [gains -> Ko1] must be > 0"),
        ({"noise": 1e-3}, [], "run.toml: [gains -> Kc] must be > 0 (got -1)"),
        # an unknown section is named by the --set that created it, not by the file
        ({}, ["foo.bar=1"], "--set foo.bar=1: [foo] is not a known setting"),
        ({}, ["foo.a=1", "foo.b=2"], "--set foo.a=1 and --set foo.b=2: [foo] is not a known"),
        ({}, ["gains.nope=1"], "--set gains.nope=1: [gains -> nope] is not a known setting"),
    ],
)
def test_validation_errors_name_the_origin(tmp_path, flags, sets, text):
    cfg = tmp_path / "run.toml"
    cfg.write_text("[gains]\nKc = -1\n" if "Kc" in text else "")
    with pytest.raises(ConfigError) as err:
        Scenario(config=cfg, sets=sets, **flags).load()
    assert text.replace("run.toml", str(cfg)) in str(err.value)


def test_layer_refuses_a_value_into_a_value():
    with pytest.raises(
        ConfigError, match=r"x.toml: \[simulation\] must be a table \(got 5\); --dt and --duration"
    ):
        layer({"simulation": 5}, "x.toml", given({"dt": 0.1, "duration": 1.0}))
    with pytest.raises(RobotfbError, match=r"--set gains\.Kc=2: gains was set to a value"):
        layer({}, None, given({}, ["gains=1", "gains.Kc=2"]))
    assert Given(("a",), 1, "--set a=1").is_set


def test_build_errors_name_the_origin_without_rewriting():
    from robotfb.sim.build import build

    cfg, origins = Scenario(q0="0.1,0.2,0.3").load()
    with pytest.raises(ConfigError, match=r"^--q0: has 3 values"):
        build(cfg, origins)
    cfg, origins = Scenario(sets=["initial.q0=[0.1, 0.2, 0.3]"]).load()
    with pytest.raises(
        ConfigError, match=r"^--set initial.q0=\[0.1, 0.2, 0.3\]: \[initial -> q0\] has 3"
    ):
        build(cfg, origins)
    with pytest.raises(ConfigError, match=r"^\[initial -> q0\] has 3"):  # no origin to name
        build(parse_config({"initial": {"q0": [0.1, 0.2, 0.3]}}))


@pytest.mark.parametrize(
    "command", ["simulate", "config", "compare", "check-gains", "sweep", "tune", "roa"]
)
def test_every_scenario_command_takes_the_same_scenario_options(command):
    r = CliRunner().invoke(app, [command, "--help"], terminal_width=200)
    assert r.exit_code == 0
    options = ["--config", "--robot", "--trajectory", "--dt", "--duration", "--counts", "--noise",
               "--seed", "--delay", "--torque-limit", "--q0", "--set"]  # fmt: skip
    for opt in options:
        assert opt in r.stdout, (command, opt)
    assert "--observer" in r.stdout  # compare: the compared observers


@pytest.mark.parametrize("command", ["sweep", "tune", "roa"])
def test_explore_commands_apply_set_and_dt(command, tmp_path):
    """sweep, tune and roa used to ignore --set, --observer and --dt: the error names them now."""
    args = {
        "sweep": ["sweep", "--vary", "gains.Kc=5,10", "--out", str(tmp_path / "a.csv")],
        "tune": ["tune", "--vary", "gains.Kc=5:10", "--storage", f"sqlite:///{tmp_path}/s.db"],
        "roa": ["roa", "--samples", "2"],
    }[command]
    r = CliRunner().invoke(app, [*args, "--set", "gains.Ko1=-3"])
    assert r.exit_code == 2 and "--set gains.Ko1=-3: [gains -> Ko1] must be > 0" in r.stderr
    r = CliRunner().invoke(app, [*args, "--dt", "-1"])
    assert r.exit_code == 2 and "--dt must be > 0" in r.stderr
    r = CliRunner().invoke(app, [*args, "--observer", "levnt"])
    assert r.exit_code == 2 and "--observer: unknown observer 'levnt'" in r.stderr


def test_check_gains_takes_its_configuration_once(tmp_path):
    cfg = tmp_path / "a.toml"
    cfg.write_text("")
    r = CliRunner().invoke(app, ["check-gains", str(cfg), "--config", str(cfg)])
    assert r.exit_code == 2 and "give the configuration once" in r.stderr


def test_a_scenario_command_declares_only_what_it_adds():
    from robotfb.cli.common import scenario_command

    with pytest.raises(TypeError, match=r"\['dt'\] are scenario options"):

        @scenario_command("x-test")
        def bad(scenario: Scenario, dt: float = 1.0) -> None:  # pragma: no cover
            pass


def _tiny_app():
    """A new command written as the rule says: ``@scenario_command`` and only its own option
    (``--scale``); it loads and builds the scenario and prints the values the flags set."""
    import json
    from typing import Annotated

    import typer

    from robotfb.cli.common import _user_errors, scenario_command

    tiny = typer.Typer()

    @tiny.callback()
    def _root() -> None:
        pass

    @scenario_command("tiny", on=tiny, config_argument=True)
    def tiny_cmd(
        scenario: Scenario, scale: Annotated[float, typer.Option("--scale")] = 1.0
    ) -> None:
        with _user_errors():
            from robotfb.sim.build import build

            cfg, origins = scenario.load()
            setup = build(cfg, origins)
            data = cfg.model_dump(mode="json")
            out = {}
            for _, key in FLAG_KEYS.values():
                section, field = key.split(".")
                out[key] = data[section][field]
            out["gains.Ko1"] = data["gains"]["Ko1"]
            out["q0 built"] = [float(v) for v in setup.initial.q0]
            out["scale"] = scale
            typer.echo(json.dumps(out))

    return tiny


def test_a_new_scenario_command_takes_every_flag_set_and_config(tmp_path):
    """A command that declares no scenario option gets every scenario flag, --set and
    --config (and the CONFIG argument), each reaching its dotted key, and its errors name the
    flag, the --set or the file and field that gave the bad value."""
    import json

    tiny = _tiny_app()
    cfg = tmp_path / "a.toml"
    cfg.write_text("[gains]\nKo1 = 44.0\n")
    flags = {
        "--observer": ("high-gain", "high-gain"),
        "--controller": ("pd-gravity", "pd-gravity"),
        "--trajectory": ("circle", "circle"),
        "--dt": ("0.002", 0.002),
        "--duration": ("1.5", 1.5),
        "--counts": ("4096", 4096),
        "--noise": ("0.0001", 1e-4),
        "--seed": ("7", 7),
        "--delay": ("2", 2),
        "--torque-limit": ("30", 30.0),
        "--q0": ("0.1,0.2", [0.1, 0.2]),
    }
    assert {f for f, _ in FLAG_KEYS.values()} == {"--robot", *flags}
    args = [a for flag, (text, _) in flags.items() for a in (flag, text)]
    for how in (["--config", str(cfg)], [str(cfg)]):
        r = CliRunner().invoke(tiny, ["tiny", *how, "--robot", "planar2", *args, "--scale", "3"])
        assert r.exit_code == 0, r.output
        got = json.loads(r.stdout)
        by_flag = {flag: key for flag, key in FLAG_KEYS.values()}
        for flag, (_, want) in flags.items():
            assert got[by_flag[flag]] == want, flag
        assert got["robot.name"] == "planar2" and got["gains.Ko1"] == 44.0
        assert got["q0 built"] == [0.1, 0.2] and got["scale"] == 3.0
    r = CliRunner().invoke(tiny, ["tiny", "--config", str(cfg), "--set", "gains.Ko1=61"])
    assert r.exit_code == 0 and json.loads(r.stdout)["gains.Ko1"] == 61.0

    bad = {
        "--robot": ("nope", "--robot: unknown robot 'nope'"),
        "--observer": ("levnt", "--observer: unknown observer 'levnt'"),
        "--controller": ("nope", "--controller: unknown controller 'nope'"),
        "--trajectory": ("nope", "--trajectory: unknown trajectory 'nope'"),
        "--dt": ("-1", "--dt must be > 0"),
        "--duration": ("-1", "--duration must be > 0"),
        "--counts": ("-1", "--counts must be >= 2"),
        "--noise": ("-1", "--noise must be >= 0"),
        "--seed": ("-1", "--seed must be >= 0"),
        "--delay": ("-1", "--delay must be >= 0"),
        "--torque-limit": ("-1", "--torque-limit must be > 0"),
        "--q0": ("0.1,0.2,0.3", "--q0: has 3 values but robot 'planar2' has 2 joints"),
    }
    assert set(bad) == {f for f, _ in FLAG_KEYS.values()}
    for flag, (text, message) in bad.items():
        r = CliRunner().invoke(tiny, ["tiny", flag, text])
        assert r.exit_code == 2 and message in r.stderr, (flag, r.stderr)
        assert "Traceback" not in r.output
    r = CliRunner().invoke(tiny, ["tiny", "--set", "gains.Ko1=-3"])
    assert r.exit_code == 2 and "--set gains.Ko1=-3: [gains -> Ko1] must be > 0" in r.stderr
    cfg.write_text("[gains]\nKo1 = -3\n")
    r = CliRunner().invoke(tiny, ["tiny", str(cfg)])
    assert r.exit_code == 2 and f"{cfg}: [gains -> Ko1] must be > 0" in r.stderr
    r = CliRunner().invoke(tiny, ["tiny", str(cfg), "--config", str(cfg)])
    assert r.exit_code == 2 and "give the configuration once" in r.stderr


def test_controller_flag_is_controller_name_and_its_errors_name_it(tmp_path):
    """--controller is sugar for controller.name like --observer is for observer.name; another
    controller starts its section afresh; an unknown one is refused naming the flag."""
    items = given({"controller": "slotine-li"})
    assert [(g.key, g.value, g.origin) for g in items] == [
        (("controller", "name"), "slotine-li", "--controller")
    ]
    data = {"controller": {"name": "pd-gravity", "omega": 3.0}}
    merged, _ = layer(data, None, given({"controller": "computed-torque"}))
    assert merged["controller"] == {"name": "computed-torque"}
    r = CliRunner().invoke(app, ["simulate", "--controller", "pd-gravty", "--duration", "0.01"])
    assert r.exit_code == 2 and "--controller" in r.stderr and "pd-gravty" in r.stderr
    assert "Traceback" not in r.stderr
    r = CliRunner().invoke(app, ["compare", "--help"], terminal_width=200)
    assert r.stdout.count("--controller") == 1  # compare's own, repeatable
