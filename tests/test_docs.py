"""The documentation: the plugin guide's package is built from the page's text and runs on the
compiled driver; the quoted command outputs are what the commands print; the README's size."""

import os
import re
import sys
import tomllib
from importlib.metadata import EntryPoint
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
BLOCK = re.compile(r'^```(\w+) title="([^"]+)"\n(.*?)\n```$', re.S | re.M)
sys.path.insert(0, str(ROOT / "benchmarks"))
sys.path.insert(0, str(DOCS))
import docs_outputs  # noqa: E402 (benchmarks/docs_outputs.py)


def guide_files() -> dict[str, str]:
    """The files of the plugin guide: every code block with a title."""
    text = (DOCS / "plugins.md").read_text(encoding="utf-8")
    return {m.group(2): m.group(3) + "\n" for m in BLOCK.finditer(text)}


@pytest.fixture(scope="module")
def guide_pkg(request, tmp_path_factory):
    """The guide's package written out and importable. It lives in pytest's cache directory
    when there is one, so that numba's cache of its kernels (keyed by their source) is found
    again by the next session."""
    cache = getattr(request.config, "cache", None)
    base = cache.mkdir("plugin-guide") if cache is not None else tmp_path_factory.mktemp("pg")
    for name, text in guide_files().items():
        p = base / name
        p.parent.mkdir(parents=True, exist_ok=True)
        if not p.exists() or p.read_text(encoding="utf-8") != text:
            tmp = p.with_name(f".{p.name}.{os.getpid()}")  # atomic: workers share the place
            tmp.write_text(text, encoding="utf-8")
            os.replace(tmp, p)
    src = str(base / "src")
    sys.path.insert(0, src)
    from robotfb import registry

    added = []
    meta = tomllib.loads((base / "pyproject.toml").read_text())
    for group, reg in (("robotfb.observers", registry.observers),
                       ("robotfb.robots", registry.robots)):  # fmt: skip
        eps = reg._entry_points()
        for name, target in meta["project"]["entry-points"][group].items():
            eps[name] = EntryPoint(name, target, group)
            added.append((eps, name))
    yield base
    for eps, name in added:
        eps.pop(name, None)
    sys.path.remove(src)


def test_the_guide_has_every_file_of_its_package():
    files = guide_files()
    assert set(files) == {
        "pyproject.toml",
        "src/robotfb_example/__init__.py",
        "src/robotfb_example/alpha_beta.py",
        "src/robotfb_example/arm.py",
        "src/robotfb_example/two_link.urdf",
    }
    meta = tomllib.loads(files["pyproject.toml"])
    eps = meta["project"]["entry-points"]
    for group, module in (("robotfb.observers", "alpha_beta"), ("robotfb.robots", "arm")):
        (target,) = eps[group].values()
        assert target.startswith(f"robotfb_example.{module}:")


def test_guide_observer_passes_conformance_and_is_exact_on_a_ramp(guide_pkg):
    from robotfb_example.alpha_beta import AlphaBetaObserver

    from robotfb.context import BuildContext
    from robotfb.observers.base import observer_input
    from robotfb.observers.conformance import check_observer

    obs = AlphaBetaObserver(None, BuildContext(n=2, dt=1e-3))
    assert check_observer(obs)["kernels"] is True
    # constant velocity: the filter's steady state is exact (closed form: v)
    v = np.array([0.3, -1.2])
    st = obs.init(np.zeros(2), np.zeros(2), np.zeros(2))
    for k in range(1, 3001):
        st, qh, qhd = obs.step(st, observer_input(v * k * 1e-3))
    np.testing.assert_allclose(qhd, v, rtol=1e-9)
    np.testing.assert_allclose(qh, v * 3.0, rtol=1e-9)
    with pytest.raises(ValueError, match="must be below 4 - 2a"):
        AlphaBetaObserver(None, BuildContext(n=2, dt=1e-3), a=1.5, b=1.2)


def test_guide_robot_is_the_papers_arm(guide_pkg):
    from robotfb_example.arm import TwoLink

    from robotfb.robots.planar2 import Planar2

    arm, ref = TwoLink(None, None), Planar2()
    rng = np.random.default_rng(1)
    for q in rng.uniform(-3, 3, (5, 2)):
        np.testing.assert_allclose(arm.mass(q), ref.mass(q), atol=1e-12)
        np.testing.assert_allclose(arm.gravity(q), ref.gravity(q), atol=1e-10)


def test_guide_plugins_run_on_the_compiled_driver(guide_pkg):
    from robotfb import simulate

    fast = {"simulation": {"duration": 3.0, "engine": "fast", "substeps": 1}}
    a = simulate({**fast, "observer": {"name": "alpha-beta", "start": "at-rest"}})
    assert a.completed and a.settings["observer"] == "alpha-beta"
    assert a.metrics()["final_abs_e"] < 0.1  # converging (the paper's e(0): 0.47 m)
    # the guide's arm is the paper's: the same run as the closed-form planar2
    same = {**fast, "gains": {"Kc": 10.0}, "initial": {"observer_init": "at-rest"}}
    b = simulate({**same, "robot": {"name": "two-link"}})
    ref = simulate({**same, "robot": {"name": "planar2"}, "trajectory": {"name": "paper"}})
    assert b.completed and b.settings["robot"] == "two-link"
    assert np.abs(b.e - ref.e).max() < 1e-4


def _masked(text: str) -> str:
    """Without what varies from run to run: the wall-time rows and a table's last column of
    wall times (``0.080``), the table rules and padding (their widths follow the widest value)."""
    rule = set("┏┓┗┛┡┩└┘━─┳┻╇┴┬ ")
    keep = [
        re.sub(r" \d+\.\d{3}$", " *", " ".join(line.replace("│", " ").replace("┃", " ").split()))
        for line in text.splitlines()
        if not re.search("wall time|real-time factor", line) and not set(line) <= rule
    ]
    return "\n".join(keep)


@pytest.mark.parametrize("name", list(docs_outputs.COMMANDS))
def test_quoted_outputs_are_what_the_commands_print(name):
    args, scratch, cheap = docs_outputs.COMMANDS[name]
    path = DOCS / "outputs" / f"{name}.txt"
    assert path.is_file(), f"run: uv run python benchmarks/docs_outputs.py {name}"
    assert path.read_text().startswith(f"$ robotfb {' '.join(args)}\n")
    every = os.environ.get("ROBOTFB_DOCS_ALL") and name not in docs_outputs.NOT_REPRODUCIBLE
    if cheap or every:
        got = docs_outputs.capture(args, scratch)
        assert _masked(got) == _masked(path.read_text()), f"docs/outputs/{name}.txt is stale"


def test_readme_quotes_the_captured_outputs():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(text.splitlines()) < 200
    quoted = re.findall(r"<!-- output: ([\w-]+) -->\n```text\n(.*?)```", text, re.S)
    assert quoted, "the README quotes the commands' output"
    for name, body in quoted:
        assert body == (DOCS / "outputs" / f"{name}.txt").read_text(), name


def test_hook_inserts_outputs_and_benchmark_figures():
    import hooks

    page = "a\n{{ output simulate }}\n{{ bench results_sweep.json }}\n"
    out = hooks.expand(page)
    assert "$ robotfb simulate\n" in out and "| figure | measured |" in out
    with pytest.raises(hooks.DocsNumberError, match="does not exist"):
        hooks.expand("{{ output no-such-command }}")
    with pytest.raises(hooks.DocsNumberError, match="no such figure"):
        hooks.expand('{{ bench results_sweep.json "no such figure" }}')


def test_user_docs_carry_no_issue_numbers_or_commit_hashes():
    pages = [ROOT / "README.md", *DOCS.rglob("*.md")]
    for p in pages:
        text = p.read_text(encoding="utf-8")
        assert not re.search(r"\bissues? \d+\b", text, re.I), p
        assert not re.search(r"\b(?=[0-9a-f]*[a-f])(?=[0-9a-f]*[0-9])[0-9a-f]{7,40}\b", text), p


def test_readme_links_point_to_files_that_exist():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    links = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text)
    local = [x for x in links if not re.match(r"[a-z]+://", x)]
    assert local and all((ROOT / x).exists() for x in local), local
