"""``--vary KEY=SPEC``: which configuration keys a sweep or a study changes, and to what.

KEY is any dotted configuration key (``gains.Kc``, ``simulation.dt``, ``sensing.noise_std``,
``model.mass_scale``, ``robot.l2``, ``initial.q0``...). A vector setting takes either one
element, ``initial.q0[1]`` (0-based; the other elements keep the base configuration's values,
the robot's default q0 when the file gives none), or, without an index, a scalar that sets
*every* element (``initial.q0=0.3`` is q0 = [0.3, 0.3] on planar2). SPEC is

* ``a:b:n``      n values from a to b, linearly spaced;
* ``a:b:n:log``  n values from a to b, geometrically spaced (a, b > 0);
* ``a:b`` / ``a:b:log``  the box [a, b] for random / sobol sampling and ``robotfb tune``;
* ``v1,v2,...``  these values (numbers, or words such as observer names).

``grid`` is the product of every key's values; ``random`` and ``sobol`` draw ``--samples`` points
in the box (``scipy.stats.qmc.Sobol``, scrambled and seeded, or numpy's seeded generator; log
ranges are sampled uniformly in log a..log b, a value list uniformly among its values).
Values are validated like the configuration file: an invalid key or value is an error naming the
``--vary`` flag (exit 2). Cross-block problems found only when a run is built (a singular q0, an
observer refusing the sample period) make that run "refused", not the sweep.
"""

from __future__ import annotations

import copy
import math
import re
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from robotfb.config import parse_config
from robotfb.errors import ConfigError, RobotfbError, cut

_KEY = re.compile(r"^([A-Za-z_][\w-]*(?:\.[A-Za-z_][\w-]*)*)(?:\[(\d+)\])?$")
METHODS = ("grid", "random", "sobol")
MAX_POINTS = 1_000_000
"""Largest number of points (and of runs: points x seeds) a sweep may have: a guard against a
typo such as a:b:1e9. The points are generated from their index when a run needs them (a grid
is never expanded in memory), and rows go to the file as runs finish, so memory does not grow
with the sweep; a million runs is still days of work for a 60 s scenario."""
MAX_SEED = 2**32 - 1
"""Largest ``--sample-seed`` / ``--sampler-seed`` (numpy's and Optuna's seeds are 32-bit)."""


@dataclass(frozen=True)
class Vary:
    """One ``--vary KEY=SPEC``.

    Attributes
    ----------
    text : str
        The flag's value as given (for messages).
    key : str
        ``KEY`` as given, index included (the column name in the output).
    path : tuple of str
        The dotted key split into sections.
    index : int or None
        The element of a vector setting, or None for the whole setting.
    lo, hi : float or None
        A range's end points (None for a value list).
    n : int or None
        Number of grid values of a range (None: a box for sampling only).
    log : bool
        Geometric spacing / log-uniform sampling.
    values : tuple or None
        A value list.
    """

    text: str
    key: str
    path: tuple[str, ...]
    index: int | None
    lo: float | None = None
    hi: float | None = None
    n: int | None = None
    log: bool = False
    values: tuple[Any, ...] | None = None

    def grid(self) -> list[Any]:
        """The grid values (a range needs ``a:b:n``)."""
        if self.values is not None:
            return list(self.values)
        if self.n is None:
            raise RobotfbError(
                f"--vary {self.text}: the grid needs a number of values (a:b:n), or use "
                "--method random|sobol --samples N"
            )
        assert self.lo is not None and self.hi is not None
        vals = (np.geomspace if self.log else np.linspace)(self.lo, self.hi, self.n)
        return [float(v) for v in vals]

    def at(self, u: float) -> Any:
        """The value at the unit-interval coordinate ``u`` (sampling)."""
        if self.values is not None:
            return self.values[min(int(u * len(self.values)), len(self.values) - 1)]
        assert self.lo is not None and self.hi is not None
        if self.log:
            return float(math.exp(math.log(self.lo) + u * (math.log(self.hi) - math.log(self.lo))))
        return float(self.lo + u * (self.hi - self.lo))

    def checked_values(self) -> list[Any]:
        """Values worth validating before any run: the end points or every listed value."""
        if self.values is not None:
            return list(self.values)
        return [self.lo, self.hi]


def _value(token: str) -> Any:
    t = token.strip()
    if t.lower() in ("true", "false"):
        return t.lower() == "true"
    if not t.isascii():  # int() and float() read other scripts' digits: kept as text (refused)
        return t
    for conv in (int, float):
        try:
            return conv(t)
        except ValueError:
            pass
    return t


def parse_vary(text: str, *, flag: str = "--vary") -> Vary:
    """Parse ``KEY=SPEC`` (see the module docstring).

    Raises
    ------
    RobotfbError
        For a malformed flag, naming it.
    """
    if not text.isprintable():
        raise RobotfbError(f"{flag} {cut(repr(text))}: only printable characters (no newlines)")
    key, sep, spec = text.partition("=")
    key, spec = key.strip(), spec.strip()
    where = f"{flag} {text}"
    if not sep or not key or not spec:
        raise RobotfbError(f"{where}: expected KEY=SPEC, e.g. gains.Kc=5:20:4")
    m = _KEY.match(key)
    if m is None:
        raise RobotfbError(f"{where}: KEY must be a dotted configuration key such as gains.Kc")
    path = tuple(m.group(1).split("."))
    if len(path) < 2:
        raise RobotfbError(f"{where}: KEY must name a setting inside a section, e.g. gains.Kc")
    index = int(m.group(2)) if m.group(2) is not None else None
    if index is not None:  # one spelling per element: initial.q0[01] is initial.q0[1]
        key = f"{m.group(1)}[{index}]"
    if ":" in spec:
        parts = spec.split(":")
        log = parts[-1].strip().lower() == "log"
        if log:
            parts = parts[:-1]
        if len(parts) not in (2, 3):
            raise RobotfbError(f"{where}: a range is a:b, a:b:n, a:b:log or a:b:n:log")
        try:
            lo, hi = float(parts[0]), float(parts[1])
        except ValueError:
            raise RobotfbError(f"{where}: the range ends must be numbers") from None
        if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi:
            raise RobotfbError(f"{where}: the range needs finite a <= b (got {lo:g}:{hi:g})")
        if log and lo <= 0:
            raise RobotfbError(f"{where}: a log range needs a > 0")
        n = None
        if len(parts) == 3:
            try:
                n = int(parts[2])
            except ValueError:
                raise RobotfbError(
                    f"{where}: n must be a whole number (got {parts[2]!r})"
                ) from None
            if n < 1:
                raise RobotfbError(f"{where}: n must be >= 1 (got {n})")
        return Vary(text, key, path, index, lo, hi, n, log)
    texts = spec.split(",")
    values = tuple(_value(t) for t in texts if t.strip())
    if not values:
        raise RobotfbError(f"{where}: no values")
    if len(values) < len(texts):  # "1,,2": a value left out, not silently dropped
        raise RobotfbError(f"{where}: an empty value between commas")
    seen: set[Any] = set()
    for v, t in zip(values, texts, strict=True):
        # the same run twice would be duplicated rows; 1 and 1.0 are one value, true is not 1
        same = (
            ("number", float(v))
            if isinstance(v, int | float) and not isinstance(v, bool)
            else (type(v).__name__, repr(v))
        )
        if same in seen:
            raise RobotfbError(f"{where}: the value {t.strip()} is given twice")
        seen.add(same)
    return Vary(text, key, path, index, values=values)


# ----------------------------------------------------------------------------------------------
# applying values to a configuration


def get_key(data: dict[str, Any], path: Sequence[str]) -> Any:
    cur: Any = data
    for p in path:
        if not isinstance(cur, dict) or p not in cur:
            return None
        cur = cur[p]
    return cur


def _set(data: dict[str, Any], path: Sequence[str], value: Any) -> None:
    cur = data
    for p in path[:-1]:
        nxt = cur.get(p)
        if not isinstance(nxt, dict):
            nxt = {}
            cur[p] = nxt
        cur = nxt
    cur[path[-1]] = value


@dataclass
class Base:
    """The base configuration (a dict, with the robot's run defaults) and its built vectors.

    ``vectors`` maps a dotted key to the per-joint value the built run uses (q0, dq0, qh0, y0,
    every gain), so that ``KEY[i]`` and a scalar broadcast know the other elements.
    """

    data: dict[str, Any]
    n: int
    vectors: dict[str, list[float]]
    #: the built base run (robotfb.sim.build.Setup)
    setup: Any = None

    @classmethod
    def of(cls, data: dict[str, Any], source: str | None = None) -> Base:
        """Validate and build ``data`` once and record its vectors.

        Raises
        ------
        ConfigError
            When the base configuration itself is invalid.
        """
        from robotfb.config import self_contained, with_robot_defaults
        from robotfb.sim.build import build
        from robotfb.trajectories.from_file import carry

        # the URDF's text and a trajectory file's content too: a task needs no file
        full = carry(self_contained(with_robot_defaults(copy.deepcopy(data))))
        setup = build(parse_config(full, source), source)
        g = setup.blocks.gains
        vec = {
            "initial.q0": setup.initial.q0,
            "initial.dq0": setup.initial.dq0,
            "initial.qh0": setup.initial.qh0,
            "initial.y0": setup.initial.y0,
            **{f"gains.{k}": getattr(g, k) for k in ("Ko1", "Ko2", "Ko3", "Kc")},
        }
        if setup.blocks.torque_limit is not None:
            vec["actuation.torque_limit"] = setup.blocks.torque_limit
        vectors = {k: [float(x) for x in np.atleast_1d(v)] for k, v in vec.items()}
        return cls(full, setup.n, vectors, setup)


def apply(base: Base, data: dict[str, Any], vary: Vary, value: Any) -> None:
    """Set ``vary``'s key to ``value`` in ``data`` (modified in place)."""
    dotted = ".".join(vary.path)
    current = get_key(data, vary.path)
    known = base.vectors.get(dotted)
    if isinstance(current, list | tuple):
        vec = list(current)
    elif known is not None:
        vec = list(known)
    elif vary.index is not None and isinstance(current, int | float):
        vec = [current] * base.n
    else:
        vec = None
    if vary.index is not None:
        if vec is None:
            raise RobotfbError(f"--vary {vary.text}: {dotted} is not a vector setting")
        if vary.index >= len(vec):
            raise RobotfbError(
                f"--vary {vary.text}: index {vary.index} out of range ({dotted} has "
                f"{len(vec)} elements, 0-based)"
            )
        vec[vary.index] = value
        _set(data, vary.path, vec)
    elif isinstance(value, int | float) and (
        isinstance(current, list | tuple) or (vec is not None and dotted == "initial.q0")
    ):  # a scalar for a vector setting sets every element (q0 takes a vector only)
        _set(data, vary.path, [value] * len(vec))  # type: ignore[arg-type]
    else:
        _set(data, vary.path, value)
    if dotted in ("initial.qh0", "initial.y0") and data.get("initial", {}).get("observer_init") == (
        "at-rest"
    ):
        # an explicit observer start replaces the at-rest rule (its values become the base's)
        init = data["initial"]
        init["observer_init"] = "given"
        for k in ("qh0", "y0"):
            init.setdefault(k, list(base.vectors[f"initial.{k}"]))


def configure(base: Base, varies: Sequence[Vary], values: Sequence[Any]) -> dict[str, Any]:
    """The configuration dict of one point: the base with every key set."""
    from robotfb.config import self_contained
    from robotfb.trajectories.from_file import carry

    data = copy.deepcopy(base.data)
    for v, x in zip(varies, values, strict=True):
        apply(base, data, v, x)
    return carry(self_contained(data))  # a varied robot.path or trajectory.path: its content


def check_not_given(varies: Sequence[Vary], source: Any) -> None:
    """Refuse a varied key that a flag of the command line also gives (``--duration 5
    --vary simulation.duration=1,2``: the flag would be silently replaced in every run). A
    ``--set`` of the key is the base value the sweep starts from (``--set trajectory.path=A
    --vary trajectory.path=A,B`` builds the base with A) and an element (``KEY[i]``) keeps the
    flag's other elements, so neither is refused.

    Raises
    ------
    RobotfbError
        ``--vary KEY=SPEC: --flag also gives KEY``.
    """
    from robotfb.origins import Origins

    if not isinstance(source, Origins):
        return
    for v in varies:
        origin = source.origin(v.path) if v.index is None else None
        if origin is not None and not origin.startswith("--set "):
            raise RobotfbError(
                f"--vary {v.text}: {origin} also gives {'.'.join(v.path)}, and every run would "
                "replace it; give one of them"
            )


def validate(base: Base, varies: Sequence[Vary], source: Any = None) -> None:
    """Check every key's end points / listed values like the configuration file, and (with
    the command line's ``source``, an Origins) that no flag gives a varied key
    (:func:`check_not_given`).

    Raises
    ------
    RobotfbError
        ``--vary KEY=SPEC: [section -> field] message`` for the first invalid one.
    """
    check_not_given(varies, source)
    seen: dict[tuple[str, ...], list[Vary]] = {}
    for v in varies:
        for w in seen.get(v.path, []):
            if v.index == w.index:
                raise RobotfbError(f"--vary {v.key} is given twice ({w.text!r} and {v.text!r})")
            if v.index is None or w.index is None:
                raise RobotfbError(
                    f"--vary {w.text} and --vary {v.text} both set {'.'.join(v.path)} "
                    "(a whole setting and one of its elements): give one of them"
                )
        seen.setdefault(v.path, []).append(v)
    for v in varies:
        _check_names(v)
        for x in v.checked_values():
            data = copy.deepcopy(base.data)
            apply(base, data, v, x)
            try:
                parse_config(data)
            except ConfigError as exc:
                raise RobotfbError(f"--vary {v.text}: {exc}") from None


_KINDS = {
    "robot": "robots",
    "observer": "observers",
    "trajectory": "trajectories",
    "controller": "controllers",
}


def _check_names(v: Vary) -> None:
    """A listed value of ``robot.name``, ``observer.name``, ``trajectory.name`` or
    ``controller.name`` must be a registered name (else every run of it would be refused, one
    row at a time)."""
    if len(v.path) != 2 or v.path[1] != "name" or v.path[0] not in _KINDS or v.values is None:
        return
    from robotfb import registry

    reg = getattr(registry, _KINDS[v.path[0]], None)
    if reg is None:
        return
    for x in v.values:
        try:
            reg.load(str(x))
        except RobotfbError as exc:
            first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise RobotfbError(f"--vary {v.text}: {first}") from None


def check_seed(seed: int, flag: str) -> int:
    """``seed`` when it is in 0..:data:`MAX_SEED`.

    Raises
    ------
    RobotfbError
        Naming ``flag`` otherwise.
    """
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= MAX_SEED:
        raise RobotfbError(f"{flag} must be a whole number in 0..{MAX_SEED} (got {seed!r})")
    return seed


class Points(Sequence[tuple[Any, ...]]):
    """The points of a sweep, made from their index (a grid is never expanded in memory).

    A grid's point ``i`` is the ``i``-th tuple of ``itertools.product`` of the keys' values
    (the last key varies fastest); a sample's is made from row ``i`` of the unit-cube draws.
    """

    def __init__(self, varies: Sequence[Vary], grids: list[list[Any]] | None, u: Any) -> None:
        self.varies = list(varies)
        self.grids = grids
        self.u = u
        self._n = (
            math.prod(len(g) for g in grids) if grids is not None else (len(u) if varies else 1)
        )

    def __len__(self) -> int:
        return self._n

    def _one(self, i: int) -> tuple[Any, ...]:
        if not self.varies:
            return ()
        if self.grids is not None:
            out = []
            for g in reversed(self.grids):
                i, j = divmod(i, len(g))
                out.append(g[j])
            return tuple(reversed(out))
        row = self.u[i]
        return tuple(v.at(float(x)) for v, x in zip(self.varies, row, strict=True))

    def __getitem__(self, i: Any) -> Any:  # type: ignore[override]
        if isinstance(i, slice):
            return [self._one(k) for k in range(*i.indices(self._n))]
        if i < 0:
            i += self._n
        if not 0 <= i < self._n:
            raise IndexError(i)
        return self._one(i)


def points(
    varies: Sequence[Vary], method: str, samples: int | None, seed: int
) -> list[tuple[Any, ...]]:
    """The points of a sweep: one tuple of values (in ``varies`` order) per point (a list;
    :func:`lazy_points` makes them from their index instead)."""
    return list(lazy_points(varies, method, samples, seed))


def lazy_points(varies: Sequence[Vary], method: str, samples: int | None, seed: int) -> Points:
    """The points of a sweep as a :class:`Points` sequence.

    Raises
    ------
    RobotfbError
        For an unknown method, random / sobol without ``--samples``, a bad seed, or more than
        :data:`MAX_POINTS` points.
    """
    if method not in METHODS:
        raise RobotfbError(f"--method must be one of {', '.join(METHODS)} (got {method!r})")
    if not varies:
        return Points([], [], None)
    if method == "grid":
        if samples is not None:
            raise RobotfbError("--samples is for --method random|sobol (the grid is a:b:n)")
        size = math.prod(len(v.values) if v.values is not None else (v.n or 0) for v in varies)
        if size > MAX_POINTS:
            raise RobotfbError(
                f"--vary: the grid has {size:,} points, more than the limit of {MAX_POINTS:,} "
                "(fewer values per key, or --method random|sobol --samples N)"
            )
        return Points(varies, [v.grid() for v in varies], None)
    if samples is None or samples < 1:
        raise RobotfbError(f"--method {method} needs --samples N >= 1")
    if samples > MAX_POINTS:
        raise RobotfbError(f"--samples {samples} is more than the limit of {MAX_POINTS:,}")
    check_seed(seed, "--sample-seed")
    d = len(varies)
    if method == "sobol":
        from scipy.stats import qmc

        with warnings.catch_warnings():  # balance properties want powers of 2; any N is fine
            warnings.simplefilter("ignore")
            u = qmc.Sobol(d, scramble=True, seed=seed).random(samples)
    else:
        u = np.random.default_rng(seed).random((samples, d))
    return Points(varies, None, u)
