"""Property tests of hostile input: random configurations and random small URDFs either run
(exit 0, or 1 when a stop rule ends the run) or are refused (exit 2 with ``error:`` lines); they
never raise, never print a traceback or a warning, never write to file descriptor 2 behind
Python's back. Durations are 0.05 s and sample periods >= 1 ms so every example is quick.
"""

from __future__ import annotations

import json
import math
import tempfile
import warnings
from pathlib import Path
from typing import Any

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from robotfb.cli import app

IGNORED_WARNINGS = (DeprecationWarning, PendingDeprecationWarning, ImportWarning)
PROPERTY_SETTINGS = settings(
    max_examples=25,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)

hostile_numbers = st.one_of(
    st.sampled_from([0.0, -1.0, 1.0, 0.5, 2.0, 40.0, 1e-300, 1e300, -1e300, math.inf, -math.inf]),
    st.just(math.nan),
    st.floats(-1e3, 1e3, allow_nan=False),
    st.integers(-5, 5),
)
junk = st.one_of(
    st.text(st.characters(exclude_categories=("Cs",)), max_size=8),
    st.booleans(),
    st.lists(hostile_numbers, max_size=3),
    st.dictionaries(st.sampled_from(["a", "name"]), st.integers(0, 3), max_size=2),
)
value = st.one_of(hostile_numbers, hostile_numbers, junk)

#: keys per section; values that make runs long (tiny dt, huge substeps or delays) are left out,
#: the memory and time limits are tested elsewhere
SECTIONS: dict[str, dict[str, Any]] = {
    "robot": {
        "name": st.sampled_from(["planar2", "nope", "urdf", ""]),
        "p1": value,
        "p2": value,
        "p3": value,
        "p6": value,
        "l2": value,
        "q0": st.one_of(st.lists(hostile_numbers, min_size=2, max_size=2), junk),
    },
    "gains": {"alpha": value, "Ko1": value, "Ko2": value, "Ko3": value, "Kc": value},
    "initial": {
        "q0": st.one_of(st.lists(hostile_numbers, min_size=1, max_size=3), junk),
        "dq0": value,
        "qh0": value,
        "y0": value,
        "observer_init": st.sampled_from(["given", "at-rest", "x"]),
    },
    "simulation": {
        "dt": st.one_of(st.sampled_from([1e-3, 2e-3, 0.01, 0.0, -1e-3, math.nan]), junk),
        "integrator": st.sampled_from(["rk4", "euler", "x"]),
        "substeps": st.sampled_from([1, 2, 0, -1, 1.5, "2"]),
        "record_every": st.sampled_from([1, 3, 0, -2]),
        "engine": st.sampled_from(["auto", "fast", "reference", "x"]),
    },
    "sensing": {
        "counts_per_rev": st.one_of(st.sampled_from([2, 4, 1024, 0, -3, None]), junk),
        "noise_std": value,
        "delay": st.sampled_from([0, 1, 3, -1, 2.5]),
        "seed": st.sampled_from([0, 7, -1, 1.5]),
    },
    "actuation": {"torque_limit": value},
    "stop": {"state_bound": value, "max_condition": value},
    "observer": {"name": st.sampled_from(["model-free", "levant", "high-gain", "x"])},
    "trajectory": {"name": st.sampled_from(["paper", "circle", "x"])},
}


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def to_toml(data: dict[str, dict[str, Any]]) -> str:
    """A minimal TOML writer for the generated tables (None values are left out)."""
    lines = []
    for section, items in data.items():
        lines.append(f"[{section}]")
        lines += [f"{k} = {_toml_value(v)}" for k, v in items.items() if v is not None]
    return "\n".join(lines) + "\n"


@st.composite
def configurations(draw: st.DrawFn) -> dict[str, dict[str, Any]]:
    chosen = draw(st.lists(st.sampled_from(sorted(SECTIONS)), max_size=4, unique=True))
    out = {}
    for section in chosen:
        keys = draw(st.lists(st.sampled_from(sorted(SECTIONS[section])), max_size=3, unique=True))
        out[section] = {k: draw(SECTIONS[section][k]) for k in keys}
    return out


def _check(args: list[str], capfd: Any) -> None:
    capfd.readouterr()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        r = CliRunner().invoke(app, args)
    fd = capfd.readouterr()
    assert r.exception is None or isinstance(r.exception, SystemExit), repr(r.exception)
    assert r.exit_code in (0, 1, 2), (r.exit_code, r.stderr)
    assert "Traceback" not in r.stdout + r.stderr, r.stderr
    if r.exit_code == 2 and "Usage:" not in r.stderr:
        assert r.stderr.startswith("error:"), r.stderr
    shown = [w for w in caught if not issubclass(w.category, IGNORED_WARNINGS)]
    assert not shown, [f"{w.category.__name__}: {w.message}" for w in shown]
    assert fd.err == "", fd.err[:500]


@PROPERTY_SETTINGS
@given(data=configurations())
def test_random_configurations_run_or_are_refused(data, capfd):
    with tempfile.TemporaryDirectory() as d:
        cfg = Path(d) / "cfg.toml"
        cfg.write_text(to_toml(data), encoding="utf-8")
        _check(["simulate", "-c", str(cfg), "--duration", "0.05"], capfd)


def mostly(valid: st.SearchStrategy, hostile: st.SearchStrategy) -> st.SearchStrategy:
    """``valid`` 39 times in 40, else ``hostile``: with some 25 values per arm, about half the
    random arms are valid and get built and run, the others have one or two bad values."""
    return st.integers(0, 39).flatmap(lambda k: valid if k else hostile)


def _num(lo: float, hi: float) -> st.SearchStrategy:
    return st.floats(lo, hi).map(repr)


mass = mostly(_num(0.1, 5), st.sampled_from(["0", "-1", "nan", "inf", "2kg", "1e400", ""]))
moment = mostly(_num(0.05, 0.1), st.sampled_from(["0", "-0.01", "1", "nan", "2e-3O"]))
offdiagonal = mostly(st.just("0"), st.sampled_from(["0.01", "0.2", "-0.2", "nan"]))
triple = mostly(
    st.tuples(_num(-0.5, 0.5), st.just("0"), _num(-0.5, 0.5)).map(" ".join),
    st.sampled_from(["0 nan 0", "1 2", "0 0 inf", ""]),
)
axis = mostly(
    st.sampled_from(["0 -1 0", "0 1 0", "0 0 1", "1 0 0"]),
    st.sampled_from(["0 0 0", "1 1 0", "0 x 0"]),
)
limits = mostly(
    st.sampled_from([("-3", "3"), ("0", "0"), ("-1", "1")]),
    st.sampled_from([("1", "-1"), ("0.5", "2"), ("-pi", "pi")]),
)
damping = mostly(st.sampled_from(["0", "0.5", "1"]), st.sampled_from(["-1", "inf", "x"]))
joint_q0 = mostly(st.floats(-0.9, 0.9), hostile_numbers)


@st.composite
def urdfs(draw: st.DrawFn) -> str:
    n = draw(st.integers(2, 3))
    links = ['<link name="base"/>']
    joints = []
    for i in range(1, n + 1):
        ixx, iyy, izz, ixy = draw(moment), draw(moment), draw(moment), draw(offdiagonal)
        links.append(
            f'<link name="l{i}"><inertial><origin xyz="{draw(triple)}" rpy="0 0 0"/>'
            f'<mass value="{draw(mass)}"/><inertia ixx="{ixx}" ixy="{ixy}" ixz="0" '
            f'iyy="{iyy}" iyz="0" izz="{izz}"/></inertial></link>'
        )
        lo, hi = draw(limits)
        parent = "base" if i == 1 else f"l{i - 1}"
        mimic = '<mimic joint="j1"/>' if i > 1 and draw(st.integers(0, 9)) == 0 else ""
        joints.append(
            f'<joint name="j{i}" type="{draw(mostly(st.just("revolute"), st.just("prismatic")))}">'
            f'<parent link="{parent}"/><child link="l{i}"/>'
            f'<origin xyz="{draw(triple)}" rpy="0 0 0"/><axis xyz="{draw(axis)}"/>'
            f'<limit lower="{lo}" upper="{hi}" effort="10" velocity="10"/>'
            f'<dynamics damping="{draw(damping)}"/>'
            f"{mimic}</joint>"
        )
    links.append('<link name="tool"/>')
    joints.append(
        f'<joint name="tj" type="fixed"><parent link="l{n}"/><child link="tool"/>'
        '<origin xyz="0.3 0 0" rpy="0 0 0"/></joint>'
    )
    return '<?xml version="1.0"?>\n<robot name="r">' + "".join(links + joints) + "</robot>\n"


@PROPERTY_SETTINGS
@given(urdf=urdfs(), q0=st.one_of(st.none(), st.lists(joint_q0, min_size=2, max_size=3)))
def test_random_urdfs_run_or_are_refused(urdf, q0, capfd):
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "r.urdf"
        path.write_text(urdf, encoding="utf-8")
        robot = {"name": "urdf", "path": str(path)}
        if q0 is not None:
            robot["q0"] = q0
        cfg = Path(d) / "cfg.toml"
        cfg.write_text(to_toml({"robot": robot}), encoding="utf-8")
        _check(["simulate", "-c", str(cfg), "--duration", "0.05"], capfd)


#: round 3 (issue 25): the sections the first rounds did not draw
SECTIONS3: dict[str, dict[str, Any]] = {
    "controller": {
        "name": st.sampled_from(["paper", "computed-torque", "pd-gravity", "sliding-mode", "x"]),
        "omega": value,
        "zeta": value,
        "Kp": st.one_of(value, st.lists(hostile_numbers, max_size=3)),
        "Kd": st.one_of(value, st.lists(hostile_numbers, max_size=3)),
        "posture": st.one_of(st.lists(hostile_numbers, max_size=3), junk),
        "ns_kp": value,
        "null_space": st.one_of(st.booleans(), junk),
    },
    "plant": {
        "coulomb": st.one_of(value, st.just("urdf")),
        "coulomb_velocity": value,
        "torque_time_constant": st.one_of(st.sampled_from([0.0, 0.005, 0.1]), value),
        "torque_rate_limit": value,
        "rotor_inertia": value,
        "joint_limits": st.one_of(st.booleans(), junk),
        "limit_lower": st.one_of(st.lists(hostile_numbers, max_size=3), junk),
        "limit_upper": st.one_of(st.lists(hostile_numbers, max_size=3), junk),
        "limit_stiffness": value,
        "limit_damping": value,
    },
    "trajectory": {
        "name": st.sampled_from(["paper", "file", "circle", "x"]),
        "path": st.one_of(st.sampled_from(["p.csv", "p.npz", "none.csv", "", "."]), junk),
        "bc": st.one_of(st.sampled_from(["clamped", "natural", "not-a-knot", "x"]), junk),
        "relative": st.one_of(st.booleans(), junk),
    },
}
#: the file trajectories' files: a valid CSV, a damaged NPZ
PATH_CSV = "t,x,y\n0,0.9,0.6\n1,0.91,0.6\n2,0.92,0.61\n3,0.9,0.6\n"


@st.composite
def configurations3(draw: st.DrawFn) -> dict[str, dict[str, Any]]:
    chosen = draw(st.lists(st.sampled_from(sorted(SECTIONS3)), min_size=1, max_size=3, unique=True))
    out = {}
    for section in chosen:
        keys = draw(st.lists(st.sampled_from(sorted(SECTIONS3[section])), max_size=4, unique=True))
        out[section] = {k: draw(SECTIONS3[section][k]) for k in keys}
    return out


@PROPERTY_SETTINGS
@given(data=configurations3())
def test_random_controller_plant_and_trajectory_sections(data, capfd):
    """[controller], [plant] and [trajectory] (file paths included) with hostile values run or
    are refused in one line."""
    with tempfile.TemporaryDirectory() as d:
        (Path(d) / "p.csv").write_text(PATH_CSV, encoding="utf-8")
        (Path(d) / "p.npz").write_bytes(b"PK\x03\x04 damaged")
        cfg = Path(d) / "cfg.toml"
        cfg.write_text(to_toml(data), encoding="utf-8")
        _check(["simulate", "-c", str(cfg), "--duration", "0.05"], capfd)
