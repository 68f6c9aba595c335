"""Hostile values on the command line and in files (issue 25): ``--set`` values of thousands
of digits or nested thousands deep, integers beyond TOML's 64 bits, negative or huge seeds,
sample counts and efforts of every command, a delay longer than the run. Each is one line
naming the flag, the ``--set`` or the file's field (exit 2). Hypothesis fuzzes the ``--set``
grammar: any value is parsed, refused with one line, or run; never a traceback."""

from __future__ import annotations

import tomllib

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hostile_support import run
from robotfb.cli.overrides import INT64, MAX_SET_DEPTH, nesting, parse_set, parse_value
from robotfb.errors import RobotfbError

BIG = "9" * 5000
SHORT = ["--duration", "0.02"]


@pytest.mark.parametrize(
    ("item", "fragment"),
    [
        (f"gains.Ko1={BIG}", "an integer outside the 64-bit range of TOML integers"),
        (f"gains.Ko1=-{BIG}", "an integer outside the 64-bit range"),
        (f"simulation.duration={BIG}", "--set simulation.duration=999"),
        (f"sensing.seed={BIG}", "--set sensing.seed=999"),
        (f"sensing.delay={BIG}", "--set sensing.delay=999"),
        (f"simulation.substeps={BIG}", "--set simulation.substeps=999"),
        (f"sensing.counts_per_rev={'9' * 1000}", "an integer of 1000 digits"),
        (f"gains.Ko1={'9' * 1000}", "an integer of 1000 digits"),
        (f"gains.Ko1=[{'9' * 30}, 1]", "an integer of 30 digits"),
        (f"gains={{Ko1 = {2**63}}}", "outside the 64-bit range"),
        ("gains.Ko1=" + "[" * 3000 + "]" * 3000, "nested 3000 deep (at most 16)"),
        ("gains.Ko1=" + "[" * 400 + "1" + "]" * 400, "nested 400 deep"),
        ("gains=" + "{a=" * 400 + "1" + "}" * 400, "nested 400 deep"),
        ("foo=" + "[" * 17 + "]" * 17, "nested 17 deep (at most 16)"),
        ("gains.Ko1=[[1]]", "[gains -> Ko1] must be a number"),
        ('robot.name="' + "[" * 40 + '"', "unknown robot"),
    ],
)
def test_set_values_beyond_the_grammar(item, fragment):
    err = run(["simulate", *SHORT, "--set", item], 2, fragment).stderr
    assert len(err.splitlines()) == 1


def test_the_64_bit_edges():
    assert parse_value(str(INT64[1])) == INT64[1]
    assert parse_value(str(INT64[0])) == INT64[0]
    for text in (str(INT64[1] + 1), str(INT64[0] - 1), f"[1, [{INT64[1] + 1}]]"):
        with pytest.raises(ValueError, match="64-bit range"):
            parse_value(text)


@pytest.mark.parametrize(
    ("field", "fragment"),
    [
        (f"[gains]\nKo1 = {'9' * 1000}\n", "[gains -> Ko1] is an integer of 1000 digits"),
        (f"[gains]\nKo1 = {BIG}\n", "beyond TOML's limits"),
        ("[gains]\nKo1 = " + "[" * 3000 + "]" * 3000 + "\n", "beyond TOML's limits"),
        (f"[sensing]\nseed = {2**64}\n", "[sensing -> seed] is an integer of 20 digits"),
        ("[gains]\nKo1 = " + "[" * 300 + "1" + "]" * 300 + "\n", "[gains -> Ko1] must be"),
        ("[sensing]\ndelay = 4611686018427387904\n", "[sensing -> delay] 4611686018427387904"),
    ],
)
def test_file_values_beyond_the_grammar(field, fragment, tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text(f"[simulation]\nduration = 0.02\n{field}")
    run(["simulate", "-c", cfg], 2, fragment)


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["simulate", *SHORT, "--seed", "-1"], "--seed must be >= 0"),
        (["simulate", *SHORT, "--seed", str(2**63)], "--seed is an integer of 19 digits"),
        (["simulate", *SHORT, "--seed", "9" * 30], "--seed is an integer"),
        (["simulate", *SHORT, "--set", f"sensing.seed={2**64}"], "--set sensing.seed="),
        (
            ["simulate", *SHORT, "--delay", str(2**62)],
            "--delay 4611686018427387904 samples is longer",
        ),
        (
            ["simulate", *SHORT, "--set", "sensing.delay=100"],
            "--set sensing.delay=100: [sensing -> delay]",
        ),
        (["check-gains", "--sample-seed", "-1"], "'--sample-seed'"),
        (["check-gains", "--sample-seed", str(2**63)], "'--sample-seed'"),
        (["check-gains", "--samples", "0"], "'--samples'"),
        (["check-gains", "--samples", "-5"], "'--samples'"),
        (["check-gains", "--samples", "99999999999"], "'--samples'"),
        (["check-gains", "--effort", "nan"], "--effort"),
        (["roa", *SHORT, "--sample-seed", "-1"], "'--sample-seed'"),
        (["roa", *SHORT, "--theorem-samples", "-4"], "'--theorem-samples'"),
        (["roa", *SHORT, "--theorem-samples", "99999999999"], "'--theorem-samples'"),
        (["roa", *SHORT, "--theorem-effort", "-4"], "'--theorem-effort'"),
        (["roa", *SHORT, "--theorem-effort", "nan"], "--theorem-effort"),
        (["roa", *SHORT, "--theorem-effort", "1e12"], "'--theorem-effort'"),
        (["roa", *SHORT, "--samples", "-3"], "--samples must be in 1..1000000"),
        (["sweep", *SHORT, "--vary", "gains.Ko1=40", "--sample-seed", "-1"], "'--sample-seed'"),
        (
            ["tune", *SHORT, "--vary", "gains.Ko1=40:50", "--sampler-seed", str(2**32)],
            "'--sampler-seed'",
        ),
        (["tune", *SHORT, "--vary", "gains.Ko1=40:50", "--sampler-seed", "-1"], "'--sampler-seed'"),
        (
            ["tune", *SHORT, "--vary", "gains.Ko1=40:50", "--check-samples", "-5"],
            "'--check-samples'",
        ),
        (
            ["tune", *SHORT, "--vary", "gains.Ko1=40:50", "--check-samples", "0"],
            "'--check-samples'",
        ),
        (["tune", *SHORT, "--vary", "gains.Ko1=40:50", "--check-effort", "-5"], "'--check-effort'"),
        (["tune", *SHORT, "--vary", "gains.Ko1=40:50", "--check-effort", "nan"], "--check-effort"),
        (["compare", *SHORT, "-o", "kalman", "--seed", "-1"], "--seed must be >= 0"),
        (["compare", *SHORT, "-o", "kalman", "--seeds", "-3"], "'--seeds'"),
        (["config", "--seed", str(2**63)], "--seed is an integer"),
        (["simulate", "--duration", "1e9"], "plant steps: at least 36.8 h on this engine"),
    ],
)
def test_seeds_counts_and_efforts_are_bounded(args, fragment):
    run(args, 2, fragment)


def test_the_largest_seed_runs():
    run(["simulate", *SHORT, "--noise", "0.001", "--seed", str(INT64[1])], 0, "completed")


# -- properties of the --set grammar ---------------------------------------------------------

PROPS = settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
toml_text = st.text(st.sampled_from(list("[]{}=,.\"'0123456789eE+-_ab xyz#\\")), max_size=60)


@PROPS
@given(text=toml_text)
def test_parse_value_is_a_value_a_string_or_one_error(text):
    try:
        value = parse_value(text)
    except ValueError as exc:
        assert "nested" in str(exc) or "64-bit" in str(exc)
        return
    if isinstance(value, str) and value == text:
        return  # not TOML: taken as the string
    assert tomllib.loads(f"v = {text}")["v"] == value


printable = st.characters(min_codepoint=32, max_codepoint=126, exclude_characters='"\\')
nested = st.recursive(
    st.one_of(st.integers(INT64[0], INT64[1]), st.floats(allow_nan=False), st.booleans(),
              st.text(printable, max_size=5)),
    lambda inner: st.one_of(st.lists(inner, max_size=3),
                            st.dictionaries(st.sampled_from(["a", "b"]), inner, max_size=2)),
    max_leaves=12,
)  # fmt: skip


def _toml(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_toml(x)}" for k, x in v.items()) + "}"
    return str(v)


def _depth(v) -> int:
    if isinstance(v, list):
        return 1 + max((_depth(x) for x in v), default=0)
    if isinstance(v, dict):
        return 1 + max((_depth(x) for x in v.values()), default=0)
    return 0


@PROPS
@given(value=nested)
def test_values_within_the_limits_round_trip(value):
    text = _toml(value)
    assert nesting(text) >= _depth(value)
    if _depth(value) <= MAX_SET_DEPTH:
        assert parse_value(text) == value


@PROPS
@given(
    key=st.sampled_from(["gains.Ko1", "gains", "sensing.seed", "simulation.dt", "initial.q0",
                         "robot.name", "observer", "foo.bar", "stop.state_bound"]),
    text=st.one_of(toml_text, nested.map(_toml)),
)  # fmt: skip
def test_any_set_is_configured_or_refused_in_one_line(key, text):
    try:
        parse_set(f"{key}={text}")
    except RobotfbError as exc:
        assert "\n" not in str(exc)
    assert run(["config", "--set", f"{key}={text}"], None).exit_code in (0, 2)
