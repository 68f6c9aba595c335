"""--vary parsing, applying values to a configuration, and the points of a sweep."""

import numpy as np
import pytest

from robotfb.config import parse_config
from robotfb.errors import RobotfbError
from robotfb.explore import spec


def test_parse_ranges_and_lists():
    v = spec.parse_vary("gains.Kc=5:20:4")
    assert (v.path, v.index, v.grid()) == (("gains", "Kc"), None, [5.0, 10.0, 15.0, 20.0])
    v = spec.parse_vary("simulation.dt=1e-4:1e-2:3:log")
    assert v.log and np.allclose(v.grid(), [1e-4, 1e-3, 1e-2], rtol=1e-12)
    v = spec.parse_vary("initial.q0[1]=0.1,0.2")
    assert (v.path, v.index, v.grid()) == (("initial", "q0"), 1, [0.1, 0.2])
    v = spec.parse_vary("observer.name=levant,kalman")
    assert v.grid() == ["levant", "kalman"]
    v = spec.parse_vary("sensing.counts_per_rev=1024,4096")
    assert v.grid() == [1024, 4096] and isinstance(v.grid()[0], int)


@pytest.mark.parametrize(
    ("text", "msg"),
    [
        ("gains.Kc", "expected KEY=SPEC"),
        ("Kc=1:2:3", "inside a section"),
        ("gains.Kc=1:2:x", "whole number"),
        ("gains.Kc=3:1:2", "a <= b"),
        ("gains.Kc=0:1:3:log", "a > 0"),
        ("gains.Kc=1:2:3:4", "a range is"),
    ],
)
def test_parse_errors_name_the_flag(text, msg):
    with pytest.raises(RobotfbError, match=msg) as exc:
        spec.parse_vary(text)
    assert str(exc.value).startswith(f"--vary {text}")


def test_grid_needs_n_and_sampling_needs_samples():
    v = spec.parse_vary("gains.Kc=1:2")
    with pytest.raises(RobotfbError, match="a:b:n"):
        spec.points([v], "grid", None, 0)
    with pytest.raises(RobotfbError, match="--samples"):
        spec.points([v], "sobol", None, 0)


def test_grid_is_the_product():
    a, b = spec.parse_vary("gains.Kc=1:3:3"), spec.parse_vary("gains.Ko1=10,20")
    pts = spec.points([a, b], "grid", None, 0)
    assert pts == [(x, y) for x in (1.0, 2.0, 3.0) for y in (10, 20)]


@pytest.mark.parametrize("method", ["random", "sobol"])
def test_sampling_stays_in_the_box_and_is_seeded(method):
    a = spec.parse_vary("gains.Kc=2:50:log")
    b = spec.parse_vary("gains.Ko1=10:20")
    c = spec.parse_vary("observer.name=levant,kalman,exact")
    pts = spec.points([a, b, c], method, 64, seed=3)
    arr = np.array([(x, y) for x, y, _ in pts])
    assert len(pts) == 64
    assert arr[:, 0].min() >= 2 and arr[:, 0].max() <= 50
    assert arr[:, 1].min() >= 10 and arr[:, 1].max() <= 20
    assert {z for *_, z in pts} == {"levant", "kalman", "exact"}
    # log-uniform: about half the points below the geometric middle sqrt(2 * 50) = 10
    assert 20 <= int((arr[:, 0] < 10).sum()) <= 44
    assert spec.points([a, b, c], method, 64, seed=3) == pts
    assert spec.points([a, b, c], method, 64, seed=4) != pts


def test_vector_keys_index_and_broadcast():
    base = spec.Base.of({})
    data = spec.configure(
        base, [spec.parse_vary("initial.q0[1]=0.7"), spec.parse_vary("gains.Kc[0]=3")], [0.7, 3]
    )
    assert data["initial"]["q0"] == [0.4, 0.7]  # the other element: the robot's default q0
    assert data["gains"]["Kc"] == [3, 10.0]
    data = spec.configure(base, [spec.parse_vary("initial.q0=0.3")], [0.3])
    assert data["initial"]["q0"] == [0.3, 0.3]  # a scalar sets every element
    cfg = parse_config(spec.configure(base, [spec.parse_vary("gains.Kc=7")], [7.0]))
    assert cfg.gains.Kc == 7.0
    with pytest.raises(RobotfbError, match="out of range"):
        spec.configure(base, [spec.parse_vary("initial.q0[2]=0.1")], [0.1])
    with pytest.raises(RobotfbError, match="not a vector setting"):
        spec.configure(base, [spec.parse_vary("simulation.dt[0]=0.1")], [0.1])


def test_observer_start_replaces_at_rest():
    base = spec.Base.of({"initial": {"observer_init": "at-rest"}})
    data = spec.configure(base, [spec.parse_vary("initial.qh0[0]=0.1")], [0.1])
    init = data["initial"]
    assert init["observer_init"] == "given"
    assert init["qh0"] == [0.1, 0.4] and init["y0"] == pytest.approx([-4.0, -4.0])


def test_validate_like_the_config_file():
    base = spec.Base.of({})
    for text, msg in [
        ("gains.Kx=1:2:2", "[gains -> Kx] is not a known setting"),
        ("gains.Kc=-1:2:2", "[gains -> Kc] must be > 0"),
        ("simulation.integrator=rk4,midpoint", "[simulation -> integrator]"),
    ]:
        with pytest.raises(RobotfbError, match=msg.replace("[", r"\[")) as exc:
            spec.validate(base, [spec.parse_vary(text)])
        assert str(exc.value).startswith(f"--vary {text}: ")
    with pytest.raises(RobotfbError, match="twice"):
        spec.validate(base, [spec.parse_vary("gains.Kc=1,2"), spec.parse_vary("gains.Kc=3")])


def test_too_many_points_is_an_error_not_a_hang():
    v = spec.parse_vary("gains.Kc=1:2:100000")
    w = spec.parse_vary("gains.Ko1=1:2:1000")
    with pytest.raises(RobotfbError, match="more than"):
        spec.points([v, w], "grid", None, 0)
    with pytest.raises(RobotfbError, match="more than"):
        spec.points([v], "random", 10**9, 0)
