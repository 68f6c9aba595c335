"""Hostile saved runs and output files (issue 25): ``robotfb plot`` on damaged, truncated, empty
or ill-shaped .npz/.csv files, wrong kinds and metadata; ``config --out`` at a directory or an
unwritable file. Each is refused with one line naming the file (exit 2), never a traceback;
a plot that cannot be written is a failed command (exit 1). Property tests mutate a good file
at random: reading it either gives a consistent run or one ValueError naming the file."""

from __future__ import annotations

import errno
import json
import os
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hostile_support import run
from robotfb import simulate
from robotfb.runfile import load_run, read_run
from robotfb.sim.result import SERIES


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    """A short planar2 run saved as .npz and .csv, and its arrays and lines."""
    d = tmp_path_factory.mktemp("runs")
    res = simulate({"simulation": {"duration": 0.05}})
    npz, csv = res.save(d / "good.npz"), res.save(d / "good.csv")
    res.save(d / "good.parquet")
    with np.load(npz) as z:
        arrays = {k: z[k] for k in z.files}
    lines = csv.read_text().splitlines()
    return {"npz": npz, "csv": csv, "parquet": d / "good.parquet", "arrays": arrays, "lines": lines}


def _npz(good, path: Path, drop=(), **replace) -> Path:
    arrays = {k: v for k, v in good["arrays"].items() if k not in drop}
    arrays.update(replace)
    np.savez(path, **arrays)
    return path


def _csv(path: Path, lines: list[str]) -> Path:
    path.write_text("\n".join(lines) + "\n")
    return path


def _legacy(lines, key, text):
    """A CSV of older versions: the metadata as ``#`` lines after the header."""
    return [lines[0], f"# {key}: {text}", *lines[1:]]


def _sidecar(good, d: Path, text: str) -> Path:
    (d / "r.json").write_text(text)
    return _csv(d / "r.csv", good["lines"])


def _rows(lines):
    return [x for x in lines[1:] if not x.startswith("#")]


N = 51  # samples of the good run (0.05 s at 1 ms)
Z2 = np.zeros((N, 2))
NPZ_CASES = {
    "npz-truncated-half": lambda g, d: _bytes(
        d, g["npz"].read_bytes()[: g["npz"].stat().st_size // 2]
    ),
    "npz-truncated-header": lambda g, d: _bytes(d, g["npz"].read_bytes()[:100]),
    "npz-garbage-zip": lambda g, d: _bytes(d, b"PK\x03\x04" + bytes(range(256)) * 2),
    "npz-random-bytes": lambda g, d: _bytes(d, bytes((i * 37) % 256 for i in range(900))),
    "npz-empty-file": lambda g, d: _bytes(d, b""),
    "npz-text-file": lambda g, d: _bytes(d, b"t,q1\n0,1\n"),
    "npz-empty-zip": lambda g, d: _zip(d, {}),
    "npz-member-not-npy": lambda g, d: _zip(d, {"t.npy": b"not an array"}),
    "npz-q-1d": lambda g, d: _npz(g, d / "r.npz", q=np.zeros(N)),
    "npz-q-3d": lambda g, d: _npz(g, d / "r.npz", q=np.zeros((N, 2, 1))),
    "npz-t-short": lambda g, d: _npz(g, d / "r.npz", t=np.arange(5.0)),
    "npz-t-2d": lambda g, d: _npz(g, d / "r.npz", t=np.zeros((2, 2))),
    "npz-t-scalar": lambda g, d: _npz(g, d / "r.npz", t=np.array(1.0)),
    "npz-t-strings": lambda g, d: _npz(g, d / "r.npz", t=np.array(["a"] * N)),
    "npz-t-nonfinite": lambda g, d: _npz(g, d / "r.npz", t=np.full(N, np.nan)),
    "npz-q-complex": lambda g, d: _npz(g, d / "r.npz", q=Z2.astype(complex)),
    "npz-q-bool": lambda g, d: _npz(g, d / "r.npz", q=Z2.astype(bool)),
    "npz-no-q": lambda g, d: _npz(g, d / "r.npz", drop=("q",)),
    "npz-no-t": lambda g, d: _npz(g, d / "r.npz", drop=("t",)),
    "npz-no-samples": lambda g, d: _npz(
        g, d / "r.npz", **{k: np.zeros(0) if k == "t" else np.zeros((0, 2)) for k in SERIES}
    ),
    "npz-xd-columns": lambda g, d: _npz(g, d / "r.npz", xd=np.zeros((N, 3))),
    "npz-tau-no-columns": lambda g, d: _npz(g, d / "r.npz", tau=np.zeros((N, 0))),
    "npz-dq-columns": lambda g, d: _npz(g, d / "r.npz", dq=np.zeros((N, 1))),
    "npz-settings-not-json": lambda g, d: _npz(g, d / "r.npz", settings_json=np.array("{nope")),
    "npz-settings-a-list": lambda g, d: _npz(g, d / "r.npz", settings_json=np.array("[1]")),
    "npz-status-a-list": lambda g, d: _npz(g, d / "r.npz", status_json=np.array("[1, 2]")),
    "npz-status-completed-text": lambda g, d: _npz(
        g, d / "r.npz", status_json=np.array('{"completed": "yes"}')
    ),
    "npz-status-stop-time-text": lambda g, d: _npz(
        g, d / "r.npz", status_json=np.array('{"completed": false, "stop_time": "late"}')
    ),
    "npz-status-stopped-no-time": lambda g, d: _npz(
        g, d / "r.npz", status_json=np.array('{"completed": false}')
    ),
    "npz-status-wall-time-bool": lambda g, d: _npz(
        g, d / "r.npz", status_json=np.array('{"wall_time": true}')
    ),
    "npz-config-not-toml": lambda g, d: _npz(g, d / "r.npz", config_toml=np.array("[[[x")),
    "npz-config-simulation-value": lambda g, d: _npz(
        g, d / "r.npz", config_toml=np.array("simulation = 5")
    ),
    "npz-config-an-int-array": lambda g, d: _npz(g, d / "r.npz", config_toml=np.arange(3)),
    "npz-pickled-object": lambda g, d: _pickled(g, d),
}
CSV_CASES = {
    "csv-empty-file": lambda g, d: _csv(d / "r.csv", []),
    "csv-no-header": lambda g, d: _csv(d / "r.csv", g["lines"][1:]),
    "csv-header-only": lambda g, d: _csv(d / "r.csv", g["lines"][:1]),
    "csv-ragged-row": lambda g, d: _csv(d / "r.csv", [*g["lines"], "1,2"]),
    "csv-text-row": lambda g, d: _csv(d / "r.csv", [*g["lines"], ",".join(["x"] * 17)]),
    "csv-rows-short-of-header": lambda g, d: _csv(
        d / "r.csv", [g["lines"][0], *(",".join(r.split(",")[:-1]) for r in _rows(g["lines"]))]
    ),
    # the metadata as comment lines (files of older versions), damaged
    "csv-settings-not-json": lambda g, d: _csv(d / "r.csv", _legacy(g["lines"], "settings", "{x")),
    "csv-status-a-number": lambda g, d: _csv(d / "r.csv", _legacy(g["lines"], "status", "3")),
    # the sidecar beside the CSV, damaged
    "csv-sidecar-not-json": lambda g, d: _sidecar(g, d, "{x"),
    "csv-sidecar-a-list": lambda g, d: _sidecar(g, d, "[1]"),
    "csv-sidecar-status-a-number": lambda g, d: _sidecar(g, d, '{"status": 3}'),
    "csv-sidecar-config-not-text": lambda g, d: _sidecar(g, d, '{"config_toml": 3}'),
    "csv-config-not-toml": lambda g, d: _csv(
        d / "r.csv", [g["lines"][0], "# [[[[x", *g["lines"][1:]]
    ),
    "csv-only-t": lambda g, d: _csv(d / "r.csv", ["t", "0", "1"]),
    "csv-two-t": lambda g, d: _csv(d / "r.csv", ["t,t,q1", "1,2,3"]),
    "csv-unknown-column": lambda g, d: _csv(
        d / "r.csv", [g["lines"][0].replace("q1", "w1"), *g["lines"][1:]]
    ),
    "csv-columns-out-of-order": lambda g, d: _csv(
        d / "r.csv", [g["lines"][0].replace("q1,q2", "q2,q1"), *g["lines"][1:]]
    ),
    "csv-not-utf8": lambda g, d: _bytes(d, b"t,q1\n\xff\xfe\x00garbage", "r.csv"),
}


def _bytes(d: Path, data: bytes, name: str = "r.npz") -> Path:
    (d / name).write_bytes(data)
    return d / name


def _zip(d: Path, members: dict[str, bytes]) -> Path:
    with zipfile.ZipFile(d / "r.npz", "w") as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    return d / "r.npz"


def _pickled(good, d: Path) -> Path:
    arrays = dict(good["arrays"])
    arrays["q"] = np.array([object()] * N, dtype=object)
    np.savez(d / "r.npz", **arrays)
    return d / "r.npz"


@pytest.mark.parametrize("case", sorted({**NPZ_CASES, **CSV_CASES}))
def test_damaged_saved_run_is_one_line_naming_the_file(case, good, tmp_path):
    path = {**NPZ_CASES, **CSV_CASES}[case](good, tmp_path)
    out = run(["plot", path, "--plot", tmp_path / "f.png"], 2, f"error: {path}: ")
    assert len(out.stderr.splitlines()) == 1
    assert not (tmp_path / "f.png").exists()


def test_messages_say_what_is_wrong(good, tmp_path):
    def msg(case):
        with pytest.raises(ValueError) as info:
            load_run(NPZ_CASES.get(case, CSV_CASES.get(case))(good, tmp_path))
        return str(info.value)

    assert "the file is empty" in msg("npz-empty-file")
    assert "series 'q' has shape (51,), expected (samples, columns)" in msg("npz-q-1d")
    assert "series 'q' has 51 samples, t has 5" in msg("npz-t-short")
    assert "not real numbers (dtype complex128)" in msg("npz-q-complex")
    assert "no q" in msg("npz-no-q")
    assert "no samples" in msg("npz-no-samples")
    assert "series 'xd' has 3 columns, 'x' has 2" in msg("npz-xd-columns")
    assert "status: a stopped run needs a stop_time" in msg("npz-status-stopped-no-time")
    assert "settings: expected a JSON object, got list" in msg("npz-settings-a-list")
    assert "holds Python objects" in msg("npz-pickled-object")
    assert "unknown column 'w1'" in msg("csv-unknown-column")
    assert "column 'q2' out of order" in msg("csv-columns-out-of-order")
    assert "r.json: not the metadata of a saved run" in msg("csv-sidecar-not-json")
    assert "the metadata must be a JSON object" in msg("csv-sidecar-a-list")
    assert "status: expected a JSON object, got int" in msg("csv-sidecar-status-a-number")


@pytest.mark.parametrize("kind", ["npz", "csv", "parquet"])
def test_good_files_plot(kind, good, tmp_path):
    run(["plot", good[kind], "--plot", tmp_path / "f.png"], 0, "wrote")
    assert (tmp_path / "f.png").stat().st_size > 0


def test_nan_values_are_a_run_not_an_error(good, tmp_path):
    """A diverged run's series may hold NaN (its stop rule ended it): it is plotted."""
    path = _npz(good, tmp_path / "r.npz", dq=np.full((N, 2), np.nan))
    run(["plot", path, "--plot", tmp_path / "f.png"], 0, "wrote")


@pytest.mark.parametrize("kind", ["npz", "csv", "parquet"])
def test_reading_every_kth_row_equals_striding_the_whole(kind, good, monkeypatch):
    import robotfb.runfile as rf

    monkeypatch.setattr(rf, "READ_BLOCK_BYTES", 64)  # many blocks: the stride crosses them
    whole = load_run(good[kind])
    for cap in (1, 7, 10, 50, 51, 1000):
        part, stride, total = read_run(good[kind], cap)
        assert total == N
        assert stride == (-(-N // cap) if cap < N else 1)
        assert len(part.t) <= cap
        for k in SERIES:
            np.testing.assert_array_equal(getattr(part, k), getattr(whole, k)[::stride])


def test_plot_decimates_a_long_run(good, tmp_path, monkeypatch):
    import robotfb.cli.plot_cmd as pc

    monkeypatch.setattr(pc, "PLOT_MAX_ROWS", 10)
    out = run(["plot", good["npz"], "--plot", tmp_path / "f.png"], 0)
    assert "51 samples, plotting every 6th (9)" in out.stdout


@pytest.mark.parametrize(
    ("case", "exit", "fragment"),
    [
        ("dir", 2, "is a directory, not a saved run"),
        ("missing", 2, "no such saved run"),
        ("suffix", 2, "a saved run is a .npz, .csv or .parquet file"),
        ("plot-is-dir", 2, "is a directory"),
        ("plot-suffix", 2, "--plot"),
        ("plot-no-parent", 2, "does not exist"),
    ],
)
def test_bad_paths(case, exit, fragment, good, tmp_path):
    (tmp_path / "d.npz").mkdir()
    (tmp_path / "fig.png").mkdir()
    (tmp_path / "run.txt").write_text("x")
    runs = {"dir": "d.npz", "missing": "no.npz", "suffix": "run.txt"}
    plots = {"plot-is-dir": "fig.png", "plot-suffix": "f.txt", "plot-no-parent": "no/f.png"}
    run_arg = tmp_path / runs[case] if case in runs else good["npz"]
    plot_arg = tmp_path / plots.get(case, "f.png")
    run(["plot", run_arg, "--plot", plot_arg], exit, fragment)


def test_plot_on_a_full_disk_is_a_failed_command(good, tmp_path, monkeypatch):
    import robotfb.plots

    def full(*a, **k):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(robotfb.plots, "plot_run", full)
    run(["plot", good["npz"], "--plot", tmp_path / "f.png"], 1, "No space left on device")


def test_config_out_names_the_problem(tmp_path):
    (tmp_path / "d").mkdir()
    run(["config", "--out", tmp_path / "d"], 2, f"--out {tmp_path / 'd'}: is a directory")
    if Path("/dev/full").exists():
        run(["config", "--out", "/dev/full"], 2, "could not be written (No space left")
    run(["config", "--out", "/proc/no/such.toml"], 2, "could not be written")
    run(["config", "--out", tmp_path / "new" / "c.toml"], 0, "wrote")
    assert "[gains]" in (tmp_path / "new" / "c.toml").read_text()


# -- properties: random damage to a good file ---------------------------------------------------

PROPS = settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck))


def _consistent(res) -> None:
    n = len(res.t)
    assert n >= 1 and all(getattr(res, k).shape[0] == n for k in SERIES)
    assert res.q.shape == res.dq.shape == res.qh.shape == res.dqh.shape
    assert res.x.shape == res.xd.shape == res.e.shape


@PROPS
@given(
    cut=st.integers(0, 4000),
    flips=st.lists(st.tuples(st.integers(0, 4000), st.integers(1, 255)), max_size=4),
)
def test_damaged_npz_bytes(good, tmp_path_factory, cut, flips):
    data = bytearray(good["npz"].read_bytes())
    data = data[: len(data) - cut] if cut else data
    for at, x in flips:
        if data:
            data[at % len(data)] ^= x
    p = tmp_path_factory.mktemp("p") / "r.npz"
    p.write_bytes(bytes(data))
    try:
        _consistent(load_run(p))
    except ValueError as exc:
        assert str(exc).startswith(str(p)) and "\n" not in str(exc)


series_value = st.one_of(
    st.integers(0, 60).flatmap(
        lambda n: st.sampled_from(
            [np.zeros(n), np.zeros((n, 2)), np.zeros((n, 3)), np.zeros((n, 2, 2))]
        )
    ),
    st.sampled_from(
        [
            np.array(1.0),
            np.array(["a", "b"]),
            np.zeros((N, 2), dtype=complex),
            np.zeros((N, 2), dtype=np.int8),
        ]
    ),
)
meta_value = st.one_of(
    st.text(max_size=30).map(np.array),
    st.sampled_from(
        ['{"completed": false}', '{"stop_time": null}', "[]", "{}", "null", '{"wall_time": "x"}']
    ).map(np.array),
)


@PROPS
@given(
    drop=st.sets(
        st.sampled_from([*SERIES, "settings_json", "status_json", "config_toml"]), max_size=3
    ),
    series=st.dictionaries(st.sampled_from(SERIES), series_value, max_size=3),
    meta=st.dictionaries(
        st.sampled_from(["settings_json", "status_json", "config_toml", "units_json"]),
        meta_value,
        max_size=2,
    ),
)
def test_ill_formed_npz_entries(good, tmp_path_factory, drop, series, meta):
    p = _npz(good, tmp_path_factory.mktemp("p") / "r.npz", drop=tuple(drop), **series, **meta)
    try:
        _consistent(load_run(p))
    except ValueError as exc:
        assert str(exc).startswith(str(p)) and "\n" not in str(exc)


@PROPS
@given(
    edits=st.lists(
        st.tuples(st.integers(0, 80), st.text(st.characters(codec="utf-8"), max_size=40)),
        max_size=4,
    )
)
def test_edited_csv_lines(good, tmp_path_factory, edits):
    lines = list(good["lines"])
    for at, text in edits:
        lines[at % len(lines)] = text.replace("\n", " ").replace("\r", " ")
    p = _csv(tmp_path_factory.mktemp("p") / "r.csv", lines)
    try:
        _consistent(load_run(p))
    except ValueError as exc:
        assert str(exc).startswith(str(p))
        assert json.dumps(str(exc))  # printable
