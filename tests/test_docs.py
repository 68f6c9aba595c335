"""The documentation: the plugin guide's package is built from the page's text and runs on the
compiled driver; the quoted command outputs are what the commands print; the README's size."""

import json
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


# -- no measured number typed by hand ---------------------------------------------------------
#
# A page's measured numbers come through the hook's directives (docs/hooks.py). What is left of
# a page once the directives are taken out (a ``{{ value }}`` template's literal text and a
# ``{{ table }}``'s header stay: they are typed) must not look like a measurement:
#
# - a number with a unit of time, size, length, angle, torque, a percentage or a ratio
#   (``0.68 rad``, ``12 s``, ``3.7 MB``, ``4%``, ``1.9x``, ``x1.24``, ``100 times``) and a
#   number with an exponent (``7.5e-29``), unless it is a setting (``dt = 1 ms``, ``<= 2 s``);
# - a load figure (``load 16.7``, ``load average about 5``);
# - a decimal number or one with an exponent in a table's row (not its header), unless the
#   table's header names parameters (a ``default``, ``option``, ``value``, ``limit`` ... column);
#
# on every line. In a block of output (fenced as ``text`` or with no language, or indented by 4
# spaces; not source code: ``python``, ``toml``, ...) every decimal number counts
# and ``=`` makes no setting: its lines are a command's output, pasted; only a command line
# itself (``$ robotfb ...``, ``uv run ...``: its numbers are the command's arguments) is not
# checked, but a ``# comment`` after it is. Parameters and defaults that match these patterns
# are allowed per page, each with the reason (ALLOWED), and so are the sections another part of
# the project keeps (SECTIONS).

NUM = r"(?<![\w.^/-])-?\d+(?:[.,]\d+)*(?:e[-+]?\d+)?"
UNIT = r"(?:s|ms|us|µs|ns|h|min|MB|kB|GB|bytes|%|x|mm|cm|m|rad(?:/s(?:\^[23])?)?|N m(?:/s)?|1/s)"
MEASURED = re.compile(
    NUM + r"\s?" + UNIT + r"(?![\w/^])"
    r"|(?<![\w.])x\d+\.\d+"
    r"|\bload(?: average)?(?: of| at| about| is)?\s+\d"
    r"|\d\s*(?:times|fold)\b(?! per)"
    r"|(?<![\w.])\d+(?:\.\d+)?e[-+]?\d+\b"
)
DECIMAL = re.compile(r"(?<![\w.^])\d*\.\d+(?:e[-+]?\d+)?|(?<![\w.])\d+e[-+]?\d+")
SETTING = re.compile(r"(?:=|<=|>=|<|>)\s*$")
COMMAND = re.compile(r"^\s*(?:\$ |uv run |robotfb |[A-Z_]+=\S+ (?:uv run |robotfb ))")
PARAMETERS = re.compile(r"\b(?:default|option|key|meaning|item|value|limit|code)s?\b", re.I)

#: page -> {typed quantity, or the part of a line it is in: why it is not a measurement}
ALLOWED: dict[str, dict[str, str]] = {
    "EQUATIONS.md": {
        "default 1e-3": "the pseudo-inverse's damping (a default)",
        "1e-4": "a bound named in the default's rationale",
        "p1..p7 = 0.36, 0.43, 0.93, 22.344, 5.88, 1, 1": "the paper's parameters",
        "0.6 m": "the link length l2 (a parameter)",
        "0.4 rad": "q(0) (a parameter)",
        "15%": "the margin of q0's Halton search (a constant)",
        "10 1/s": "the rate Kc = 10 diag M(q0) sets (a default)",
        "1e5 rad/s": "a bound named in the default's rationale",
        "20 s": "the URDF default duration",
        "5 cm": "the URDF default circle",
    },
    "paper.md": {"0.6 m": "the link lengths (parameters)"},
    "urdf.md": {
        "to 1e-12": "the tests' tolerance",
        "to 1e-10": "the tests' tolerance",
        "10 1/s": "the rate Kc's default sets",
        "20 s": "default duration",
        "5 cm": "default circle",
    },
    "observers.md": {"200 rad/s^3": "the Kalman filter's default jerk"},
    "configuration.md": {"16 MB": "the largest configuration file read (a limit)"},
    "commands/compare.md": {"10 s": "the transient split and the tail window's cap"},
    "commands/simulate.md": {
        "10 s": "the transient split and the tail window's cap",
        "60 s": "the paper's duration",
        "3 s": "an example duration",
        "1.5 s": "half of that example (the rule)",
    },
    "commands/sweep.md": {"10 s": "the tail window's cap"},
    "commands/tune.md": {"10 s": "the default --transient"},
    "commands/roa.md": {"2%": "the bisection's tolerance"},
    "data.md": {"10 s": "the tail window's cap and the transient split"},
    "getting-started.md": {"10 s": "the tail window's cap"},
    "controllers.md": {
        "10 rad/s": "the closed-loop rate the defaults aim at",
        "5 rad/s": "pd-gravity's default omega",
        "10 s": "the circle's period and the transient split",
        "120 s": "the drift study's duration",
        "1e-4 rad": "the noise of a scenario (in its title)",
    },
    "check-gains.md": {
        "(2e-3 for rho_c, 1e-2 for rho_o": "the default tolerances",
        "1%": "the default floor margin (FLOOR_MARGIN)",
        "0.4 m": "how far the example starts off the path (its configuration)",
        "5%": "a target, not a result",
    },
    "errors.md": {
        "6 h": "the limit on a run's estimated time",
        "0.76%": "the xArm6 URDF's inertia defect (a property of the vendor's file)",
        "0.003058, 0.02364, 0.0269 kg m^2 violate the triangle inequality I3 <= I1 + I2 by 0.76%": (
            "the xArm6 URDF's principal moments (the vendor's file)"
        ),
        "0.01 s": "the duration of the memory study's runs",
        "10 s": "the cluster time-outs (constants)",
    },
    "report.md": {
        "to 1e-11": "what a log axis used to reach (an example)",
        "0.25x": "the playback speeds",
        "5x": "the playback speeds",
        "20 s": "a run's duration (the example and the UR5 default)",
        "60 s": "the paper's duration",
        "2 s": "the split of a figure's time axis",
        "1 %": "the moving RMS window",
        "4 x": "the size of the sweep grid",
        "10 s": "the duration of the pages' runs",
        "1e-4 rad": "the comparison's encoder noise",
    },
    "stability.md": {
        "to 1e-5 relative": "the test's tolerance",
        "exceeds 1e-3": "roa's default tolerance",
        "1%": "the bisection's tolerance",
        "20%": "roa's window (the last 20% of the run)",
        "1 ms": "the sample period of a check (a parameter)",
        "40 ms": "the sample period of a check (a parameter)",
        "2 s": "the circle's period and the simulation's window",
        "16 s": "the circle run's duration",
    },
    "scenarios.md": {
        "0.1 m": "the default waypoint square",
        "at most 400 times": "the workspace check's number of points (a constant)",
        "30 s": "the Coulomb study's durations",
        "20 s": "the Coulomb study's durations",
        "10 s": "the transient split",
        "0.5 N m": "Coulomb levels of the study (its parameters)",
        "1 N m": "Coulomb levels of the study (its parameters)",
        "4 N m": "Coulomb levels of the study (its parameters)",
        "60 s": "the timed runs' durations",
        "5 s": "the timed runs' durations",
        "1 ms": "the actuator lag of a timed run",
        "5 %": "the overhead allowed (a target)",
    },
    "performance.md": {
        "within 1e-9": "the anchor's agreement threshold (the script stops otherwise)",
        "0.2 s": "the driver's chunk (a constant)",
        "1 ms": "the anchor's step",
        "0.5x": "the goal (a target)",
    },
}

#: page -> headings whose text (down to the next heading) another part of the project keeps:
#: the compile-time measurements of performance.md
SECTIONS = {
    "performance.md": (
        "### What is compiled, and when",
        "### Measurements",
        "#### Compile time per block and per combination",
        "#### Per-step cost, bound against inlined",
    )
}


def _untyped(text: str) -> str:
    """``text`` without what the directives insert: a ``{{ value }}`` or ``{{ table }}``
    keeps its typed text (a template's literal parts, a table's header), ``{{ output }}`` and
    ``{{ bench }}`` go (line numbers are kept)."""
    import hooks

    def literal(template: str) -> str:
        return "".join(t for t, kind in hooks._fields(template) if kind is None)

    text = hooks.TABLE.sub(
        lambda m: "\n" + "\n".join(literal(ln) for ln in m.group(3).split("\n")) + "\n",
        text,
    )
    text = hooks.VALUE.sub(lambda m: literal(m.group(2)), text)
    return hooks.DIRECTIVE.sub("", text)


def _kept_sections(lines: list[str], headings: tuple[str, ...]) -> set[int]:
    """The line numbers (from 1) from each heading that starts with one of ``headings`` to the
    next heading."""
    out, inside = set(), False
    for k, line in enumerate(lines, 1):
        if re.match(r"#+ ", line):
            inside = line.strip().startswith(headings)
        if inside:
            out.add(k)
    return out


def hand_typed(text: str, allowed: dict[str, str] | None = None,
               sections: tuple[str, ...] = ()) -> list[tuple[int, str, str]]:  # fmt: skip
    """The numbers of a page that look measured and are typed: (line, number, line text)."""
    allowed = allowed or {}
    lines = _untyped(text).split("\n")
    skip = _kept_sections(lines, sections)
    hits, header, fence = [], "", None
    for k, line in enumerate(lines, 1):
        if line.lstrip().startswith("```"):
            fence = None if fence is not None else line.strip()[3:].split(" ")[0]
            continue
        # a code block of output (fenced as text or nothing, or indented by 4), not source
        code = fence in ("", "text") or (fence is None and line.startswith("    "))
        if k in skip:
            continue
        if COMMAND.match(line) or (code and line.lstrip().startswith("--")):
            line = line.split(" # ", 1)[1] if " # " in line else ""
        bare = line if code else re.sub(r"`[^`]*`", "", line)
        row = bare.lstrip().startswith("|")
        first = row and (k == 1 or not lines[k - 2].lstrip().startswith("|"))
        if first:
            header = bare
        found = [
            m.group(0)
            for m in MEASURED.finditer(bare)
            if code or not SETTING.search(bare[: m.start()])
        ]
        if code or (row and not first and not PARAMETERS.search(header)):  # a header: labels
            found += DECIMAL.findall(bare)
        hits += [
            (k, n, line)
            for n in found
            if not any(n.strip() in a and a in line for a in allowed)  # an allowed quantity
        ]
    return hits


def _pages() -> list[Path]:
    return sorted(DOCS.rglob("*.md"))


@pytest.mark.parametrize("page", _pages(), ids=lambda p: str(p.relative_to(DOCS)))
def test_docs_type_no_measured_number(page):
    rel = str(page.relative_to(DOCS))
    hits = hand_typed(page.read_text(encoding="utf-8"), ALLOWED.get(rel), SECTIONS.get(rel, ()))
    assert not hits, "\n".join(
        f"{rel}:{k}: {n!r} is typed: insert it with a directive (docs/hooks.py), or, if it is a "
        f"parameter, allow it in ALLOWED with the reason: {line}"
        for k, n, line in hits
    )


def test_readme_types_no_measured_number():
    """The README cannot use the hook (it is read as it is): its figures are the captured
    outputs it quotes (compared with docs/outputs by the test above), nothing else."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    text = re.sub(
        r"(<!-- output: [\w-]+ -->\n```text\n)(.*?)```",
        lambda m: m.group(1) + "\n" * m.group(2).count("\n") + "```",
        text,
        flags=re.S,
    )
    hits = hand_typed(text, {"60 s": "the paper's duration"})
    assert not hits, hits


def test_the_check_catches_a_hand_typed_figure():
    # each of these is a measured figure typed by hand: the check names it
    assert [n for _, n, _ in hand_typed("The Panda drifts by 0.68 rad over the run.")] == [
        "0.68 rad"
    ]
    assert hand_typed("the loop takes 16.3 ms (best of 20)")
    assert hand_typed("robotfb's loop takes 0.75x the time of MuJoCo's, x1.24 at most")
    assert hand_typed("measured at load 16.7 on 2 cores")
    assert hand_typed("the interpreted loop is about 100 times slower")
    assert hand_typed("its spectral radius is 7.5e-29, well inside")
    assert hand_typed("| controller | RMS |\n|---|---|\n| paper | 3.09e-05 |")
    assert hand_typed("```text\nplanar2  n=2 fast   530 ns per plant step\n```")
    assert hand_typed("    robotfb animate a.npz -o a.html   # prints: wrote a.html (3.7 MB)")
    # a value template's typed text is checked too, its fields are not
    assert hand_typed("{{ value results_mujoco.json {repeat} runs of 12.5 s }}")
    assert not hand_typed("{{ value results_mujoco.json {repeat} runs }}")
    # the same figures through the hook, and parameters, pass
    assert not hand_typed('drifts by {{ value f.json {rows[0]["drift"]:.2f} rad }} over')
    assert not hand_typed("{{ table f.json rows\n| a | b |\n|---|---|\n| {a:.2e} | {b} |\n}}")
    assert not hand_typed("at dt = 1 ms, `--duration 0.5`, `kp = 25` 1/s^2, equation (37)")
    assert not hand_typed("| option | default |\n|---|---|\n| `dwell` | 1.0 |")
    assert not hand_typed("    uv run robotfb simulate --duration 0.05 --dt 0.001")
    # an allowed parameter is allowed on its page only, and a kept section is skipped
    assert not hand_typed("a circle of 5 cm", {"5 cm": "the default circle"})
    assert hand_typed("a circle of 5 cm, 0.8 mm off", {"5 cm": "the default circle"})
    assert not hand_typed("## A\n#### B\ntook 12 s\n## C\n", sections=("#### B",))
    assert hand_typed("## A\n#### B\ntook 12 s\n## C\ntook 13 s\n", sections=("#### B",))


def test_every_directive_of_every_page_expands():
    """What the strict build checks, without the build: every output, file, figure and key a
    page names exists, and no directive is left unexpanded."""
    import hooks

    for page in [*_pages(), ROOT / "README.md"]:
        out = hooks.expand(page.read_text(encoding="utf-8"))
        assert not re.search(r"\{\{\s*(output|bench|value|table)\b", out), page


def test_hook_values_and_tables_from_json(tmp_path, monkeypatch):
    import hooks

    out = hooks.output("simulate", "RMS")
    assert out.startswith("```text\n$ robotfb simulate\n") and "RMS" in out.split("\n")[2]
    with pytest.raises(hooks.DocsNumberError, match="no line matches"):
        hooks.output("simulate", "no such line anywhere")
    (tmp_path / "benchmarks").mkdir()
    doc = {"n": 3, "rows": [{"a": 0.123456, "b": "x|y"}, {"a": 2.5, "b": "z"}],
           "by": {"u": {"t": 1e-3}, "v": {"t": 2e-3}}}  # fmt: skip
    (tmp_path / "benchmarks" / "f.json").write_text(json.dumps(doc))
    monkeypatch.setattr(hooks, "ROOT", tmp_path)
    assert hooks.expand("{{ value f.json {n} runs, best {min(r['a'] for r in rows):.2f} }}.") == (
        "3 runs, best 0.12."
    )
    table = "{{ table f.json rows\n| a | b |\n|---|---|\n| {a:.2e} | {b} |\n}}"
    assert hooks.expand(table) == "| a | b |\n|---|---|\n| 1.23e-01 | x\\|y |\n| 2.50e+00 | z |"
    by = "{{ table f.json by\n| k | t [ms] |\n|---|---:|\n| {key} | {t * 1e3:g} |\n}}"
    assert hooks.expand(by).endswith("| u | 1 |\n| v | 2 |")
    for bad, msg in (
        ("{{ value f.json {m} }}", "NameError"),
        ("{{ value f.json {rows[5]} }}", "IndexError"),
        ("{{ value g.json {n} }}", "does not exist"),
        ("{{ value f.json {n.__class__} }}", "Attribute not allowed"),
        ("{{ value f.json {__import__('os')} }}", "not allowed"),
        ("{{ value f.json {n:.2q} }}", "Unknown format code"),
        ("{{ table f.json rows\n| a |\n}}", "needs a header"),
        ("{{ table f.json n\n| a |\n|---|\n| {a} |\n}}", "not a list"),
    ):
        with pytest.raises(hooks.DocsNumberError, match=re.escape(msg)):
            hooks.expand(bad)
