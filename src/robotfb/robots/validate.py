"""Validation of robot models when they are built: refuse what is physically invalid.

Every check raises ``ValueError("field: message")``; :func:`robotfb.sim.build.build_robot` turns
the ``field`` into the place of the error (``[robot -> path] arm.urdf: link 'link1': ...``).

Rules (each a property the dynamics (12) rely on, Property 1: M(q) symmetric positive definite):

* every number finite (no NaN or inf), masses >= 0, friction and damping >= 0;
* the rotational inertia (kg m^2) of a link that a joint moves positive semi-definite and its
  principal moments satisfying the triangle inequality ``I3 <= I1 + I2`` (the moments of a real
  mass distribution; a point mass, all zero, is allowed), within a tolerance of 1e-9 relative
  plus 1e-12 kg m^2 absolute (links no joint moves do not enter M(q) and are not checked: a
  floating-base robot's base often carries a placeholder inertia). With ``[robot]
  balance_inertia = true`` a triangle violation is fixed by MuJoCo's rule (``<compiler
  balanceinertia="true">``, mjCBody::Compile: when ``A + B < C`` for any permutation of the
  principal moments, all three become their mean ``(A + B + C) / 3``; the tensor is then ``mean *
  I``, the same in every frame, and its trace is kept); off by default (the link is refused);
* planar2: ``p2 > 0`` and ``p2 p3 > p1^2``, which is ``det M = p2 p3 - p1^2 cos^2 q2 > 0`` for
  every q (the 2x2 M of (60) is then positive definite everywhere);
* a URDF robot: ``M(q0)`` positive definite (a joint that moves only massless links makes it
  singular), no mimic joint (unsupported: the chain would move as if unconstrained) unless it is
  locked, and ``q0`` within the joint limits of the URDF (``lower == upper`` means no limits).

URDF inertial, origin, axis, limit and dynamics values are read here with the standard XML parser
(documents with a DTD or entity declarations are refused, as defusedxml does) before Pinocchio
parses the file, because urdfdom replaces a value it cannot read by zero and only prints an error.
:func:`capture_stderr` captures that C++ output at the file-descriptor level.
"""

from __future__ import annotations

import math
import os
import re
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from xml.etree import ElementTree

import numpy as np

from robotfb.errors import cut

#: relative tolerance of the inertia checks (positive semi-definite, triangle inequality)
INERTIA_RTOL = 1e-9
#: absolute tolerance of the inertia checks (rounding in a file's tiny moments), kg m^2
INERTIA_ATOL = 1e-12
#: a URDF larger than this is refused before parsing, bytes
MAX_URDF_BYTES = 64 * 2**20

_NUMBER = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")


def _finite(name: str, value: Any) -> np.ndarray:
    vals = np.atleast_1d(np.asarray(value, dtype=float))
    bad = vals[~np.isfinite(vals)]
    if bad.size:
        raise ValueError(f"{name}: must be finite (got {bad[0]:g})")
    return vals


def _nonnegative(name: str, value: Any) -> None:
    vals = _finite(name, value)
    if np.any(vals < 0):
        raise ValueError(f"{name}: must be >= 0 (got {vals[vals < 0][0]:g})")


def nonfinite_option(options: Any) -> tuple[str, float] | None:
    """The first option of a plugin's options model (pydantic) holding NaN or inf, as
    ``(field, value)``; None when every number is finite. Applied to every plugin's options
    (robots, trajectories, observers) when a run is built: no option means "infinite"."""
    fields = getattr(type(options), "model_fields", None)
    if not fields:
        return None
    for name in fields:
        value = getattr(options, name, None)
        for x in value if isinstance(value, tuple | list) else (value,):
            if isinstance(x, float) and not math.isfinite(x):
                return name, x
    return None


# ----------------------------------------------------------------------------------------------
# planar2


def check_planar2(opts: Any) -> None:
    """Check :class:`~robotfb.robots.planar2.Planar2Options`: finite values, friction >= 0 and
    ``M`` of (60) positive definite for every q (``p2 > 0``, ``p2 p3 > p1^2``).

    Raises
    ------
    ValueError
        ``"field: why"`` for the first offending parameter.
    """
    for name in ("l1", "l2", "p1", "p2", "p3", "p4", "p5", "q0"):
        _finite(name, getattr(opts, name))
    for name in ("p6", "p7"):
        _nonnegative(name, getattr(opts, name))
    p1, p2, p3 = opts.p1, opts.p2, opts.p3
    if not p2 * p3 > p1 * p1:
        raise ValueError(
            f"p1: M(q) of (60) is not positive definite at every q: det M = p2 p3 - p1^2 cos^2 q2 "
            f"needs p2 p3 > p1^2 (got p2 p3 = {p2 * p3:.6g}, p1^2 = {p1 * p1:.6g})"
        )


# ----------------------------------------------------------------------------------------------
# URDF options and file


def check_urdf_options(opts: Any) -> None:
    """Check the numbers of :class:`~robotfb.robots.urdf.UrdfOptions` (finite, signs).

    Raises
    ------
    ValueError
        ``"field: why"``.
    """
    _finite("mass_scale", opts.mass_scale)
    _nonnegative("payload", opts.payload)
    _nonnegative("damping", opts.damping)
    _finite("gravity", opts.gravity)
    if opts.q0 is not None:
        _finite("q0", opts.q0)
    if opts.friction is not None:
        _nonnegative("friction", opts.friction)


@dataclass
class UrdfFacts:
    """What :func:`check_urdf_file` read: the joints with mimic tags."""

    mimic: dict[str, str] = field(default_factory=dict)  # joint -> the joint it mimics
    #: balance_inertia: the links whose moments were replaced, "link: old -> mean" each
    balanced: list[str] = field(default_factory=list)
    #: balance_inertia: the URDF's text with those links' inertia replaced (None: unchanged)
    balanced_text: str | None = None


def _num(text: str | None, what: str) -> float:
    s = (text or "").strip()
    if not _NUMBER.match(s):
        raise ValueError(f"{what} is not a number (got {cut(repr(text), 40)})")
    value = float(s)
    if not math.isfinite(value):
        raise ValueError(f"{what} is not a finite number (got {cut(repr(text), 40)})")
    return value


def _triple(text: str | None, what: str, default: str = "0 0 0") -> np.ndarray:
    parts = (default if text is None else text).split()
    if len(parts) != 3:
        raise ValueError(f"{what} must be three numbers (got {cut(repr(text), 40)})")
    return np.array([_num(p, what) for p in parts])


def _check_inertia(link: str, tensor: np.ndarray, balance: bool = False) -> float | None:
    """Refuse an invalid inertia tensor; with ``balance``, the mean of the principal moments
    when they violate the triangle inequality (MuJoCo's balanceinertia), else None."""
    eig = np.linalg.eigvalsh(tensor)
    tol = max(INERTIA_RTOL * float(np.abs(eig).max()), INERTIA_ATOL)
    shown = ", ".join(f"{x:.4g}" for x in eig)
    if eig[0] < -tol:
        raise ValueError(
            f"link {link!r}: the inertia tensor is not positive semi-definite (principal moments "
            f"{shown} kg m^2)"
        )
    if eig[2] > eig[0] + eig[1] + tol:
        if balance:
            return float(eig.sum() / 3.0)
        by = (eig[2] - eig[0] - eig[1]) / max(eig[0] + eig[1], INERTIA_ATOL)
        raise ValueError(
            f"link {link!r}: the principal moments of inertia {shown} kg m^2 violate the triangle "
            f"inequality I3 <= I1 + I2 by {by:.2%} (no mass distribution has them); [robot] "
            "balance_inertia = true replaces them by their mean, as MuJoCo's balanceinertia does"
        )
    return None


def _check_link(link: ElementTree.Element, moving: bool, facts: UrdfFacts, balance: bool) -> None:
    name = link.get("name", "?")
    inertial = link.find("inertial")
    if inertial is None:
        return
    origin = inertial.find("origin")
    if origin is not None:
        _triple(origin.get("xyz"), f"link {name!r}: inertial origin xyz")
        _triple(origin.get("rpy"), f"link {name!r}: inertial origin rpy")
    mass_el = inertial.find("mass")
    if mass_el is None:
        raise ValueError(f"link {name!r}: <inertial> has no <mass>")
    mass = _num(mass_el.get("value"), f"link {name!r}: mass value")
    if mass < 0:
        raise ValueError(f"link {name!r}: mass must be >= 0 (got {mass:g} kg)")
    inertia = inertial.find("inertia")
    if inertia is None:
        raise ValueError(f"link {name!r}: <inertial> has no <inertia>")
    c = {
        k: _num(inertia.get(k), f"link {name!r}: inertia {k}")
        for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    }
    tensor = np.array(
        [
            [c["ixx"], c["ixy"], c["ixz"]],
            [c["ixy"], c["iyy"], c["iyz"]],
            [c["ixz"], c["iyz"], c["izz"]],
        ]
    )
    if moving:  # a link no joint moves does not enter M(q)
        mean = _check_inertia(name, tensor, balance)
        if mean is not None:  # balance_inertia: mean * I (rotation-invariant: rpy is moot)
            old = ", ".join(f"{x:.4g}" for x in np.linalg.eigvalsh(tensor))
            facts.balanced.append(f"{name}: principal moments {old} -> {mean:.4g} kg m^2")
            for k in ("ixx", "iyy", "izz"):
                inertia.set(k, repr(mean))
            for k in ("ixy", "ixz", "iyz"):
                inertia.set(k, "0")


def _moving_links(root: ElementTree.Element) -> set[str]:
    """Names of the links that some non-fixed joint moves (on the path from the root)."""
    parent: dict[str, tuple[str, bool]] = {}
    for joint in root.iter("joint"):
        p, c = joint.find("parent"), joint.find("child")
        if p is not None and c is not None:
            parent[c.get("link", "")] = (p.get("link", ""), joint.get("type") != "fixed")
    moving: set[str] = set()
    for link in parent:
        seen, node = set(), link
        while node in parent and node not in seen:
            seen.add(node)
            node, moves = parent[node]
            if moves:
                moving.add(link)
                break
    return moving


def _check_joint(joint: ElementTree.Element, facts: UrdfFacts) -> None:
    name = joint.get("name", "?")
    jtype = joint.get("type", "")
    where = f"joint {name!r}"
    origin = joint.find("origin")
    if origin is not None:
        _triple(origin.get("xyz"), f"{where}: origin xyz")
        _triple(origin.get("rpy"), f"{where}: origin rpy")
    axis = joint.find("axis")
    if axis is not None and jtype not in ("fixed", "floating"):
        a = _triple(axis.get("xyz"), f"{where}: axis xyz", "1 0 0")
        if not np.linalg.norm(a) > 0:
            raise ValueError(f"{where}: axis xyz must not be zero")
    limit = joint.find("limit")
    if limit is not None:
        vals = {
            k: _num(limit.get(k), f"{where}: limit {k}")
            for k in ("lower", "upper", "effort", "velocity")
            if limit.get(k) is not None
        }
        for k in ("effort", "velocity"):
            if vals.get(k, 0.0) < 0:
                raise ValueError(f"{where}: limit {k} must be >= 0 (got {vals[k]:g})")
        if "lower" in vals and "upper" in vals and vals["lower"] > vals["upper"]:
            raise ValueError(
                f"{where}: limit lower = {vals['lower']:g} exceeds upper = {vals['upper']:g}"
            )
    dyn = joint.find("dynamics")
    if dyn is not None:
        for k in ("damping", "friction"):
            if dyn.get(k) is not None:
                v = _num(dyn.get(k), f"{where}: dynamics {k}")
                if v < 0:
                    raise ValueError(f"{where}: dynamics {k} must be >= 0 (got {v:g})")
    mimic = joint.find("mimic")
    if mimic is not None and jtype != "fixed":  # a fixed joint does not move: nothing to mimic
        facts.mimic[name] = mimic.get("joint", "?")


def check_urdf_file(path: Path, raw: bytes | None = None, balance: bool = False) -> UrdfFacts:
    """Read ``path`` (or its contents ``raw``, already read) with the XML parser and check the
    values Pinocchio would take silently; ``balance``: fix triangle violations by MuJoCo's rule
    (``facts.balanced_text``, module docstring).

    Raises
    ------
    ValueError
        ``"path: FILE: link/joint 'name': why"`` for the first invalid value, a DTD, or a file
        that is not XML or not a ``<robot>``. Mimic joints are only collected: call
        :func:`check_mimic` once the locked joints are known.
    """
    name = path.name
    try:
        size = path.stat().st_size if raw is None else len(raw)
        if size > MAX_URDF_BYTES:
            raise ValueError(f"path: {name}: {size} bytes, larger than {MAX_URDF_BYTES} (refused)")
        raw = path.read_bytes() if raw is None else raw
    except OSError as exc:
        raise ValueError(f"path: {path}: cannot read: {exc.strerror or exc}") from None
    if b"<!DOCTYPE" in raw or b"<!ENTITY" in raw:
        raise ValueError(f"path: {name}: DTD and entity declarations are not allowed in a URDF")
    try:
        root = ElementTree.fromstring(raw)
    except ElementTree.ParseError as exc:
        raise ValueError(f"path: {path} is not a valid URDF: not XML ({exc})") from None
    if root.tag != "robot":
        raise ValueError(
            f"path: {path} is not a valid URDF: the root element is <{cut(root.tag, 30)}>, "
            "not <robot>"
        )
    facts = UrdfFacts()
    moving = _moving_links(root)
    try:
        for link in root.iter("link"):
            _check_link(link, link.get("name", "?") in moving, facts, balance)
        for joint in root.iter("joint"):
            _check_joint(joint, facts)
    except ValueError as exc:
        raise ValueError(f"path: {name}: {exc}") from None
    if facts.balanced:
        facts.balanced_text = ElementTree.tostring(root, encoding="unicode")
    return facts


def check_mimic(facts: UrdfFacts, locked_joints: Sequence[str], name: str) -> None:
    """Refuse a mimic joint of the URDF ``name`` that is not among ``locked_joints``."""
    unlocked = [j for j in facts.mimic if j not in set(locked_joints)]
    if unlocked:
        j = unlocked[0]
        raise ValueError(
            f"path: {name}: joint {j!r} mimics joint {facts.mimic[j]!r}; mimic joints are not "
            f"supported (the arm would move as if {j!r} were free): remove the <mimic> tag or "
            f'lock the joint ([robot] locked_joints = ["{j}"])'
        )


# ----------------------------------------------------------------------------------------------
# the parser's C++ output


@contextmanager
def capture_stderr() -> Iterator[list[str]]:
    """Redirect file descriptor 2 to a temporary file for the block (C/C++ libraries write
    there directly); the captured text is appended to the yielded list afterwards."""
    out: list[str] = []
    try:
        saved = os.dup(2)
    except OSError:  # no fd 2 (detached): nothing to capture
        yield out
        return
    with tempfile.TemporaryFile() as tmp:
        try:
            os.dup2(tmp.fileno(), 2)
            yield out
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            out.append(tmp.read(1 << 16).decode("utf-8", "replace"))


def parser_message(text: str) -> str | None:
    """The meaning of urdfdom's output in one line, or None when it reported no error.

    urdfdom prints ``Error:   <what>`` followed by ``at line N in FILE.cpp``; the first
    ``Error`` line says what it could not read.
    """
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    errors = [ln for ln in lines if ln.lower().startswith("error")]
    if not errors:
        return None
    what = errors[0].split(":", 1)[-1].strip().split(".  ")[0]  # its first sentence
    return cut(what, 160)


# ----------------------------------------------------------------------------------------------
# the built model


def check_mass_matrix(M: np.ndarray, joints: Sequence[str], q: Any) -> None:
    """``M(q)`` must be positive definite: a joint that moves only massless links makes it
    singular (every acceleration of that joint costs no torque).

    Raises
    ------
    ValueError
        ``"path: ..."`` naming the joint when one diagonal entry is zero.
    """
    Mf = np.asarray(M, dtype=float)
    if not np.all(np.isfinite(Mf)):
        raise ValueError("path: M(q0) has non-finite entries")
    eig = np.linalg.eigvalsh(0.5 * (Mf + Mf.T))
    scale = max(float(np.abs(eig).max()), 1e-300)
    if eig[0] > 1e-12 * scale and eig[0] > 1e-300:
        return
    diag = np.diag(Mf)
    for j, d in zip(joints, diag, strict=False):
        if d <= 1e-12 * scale:
            raise ValueError(
                f"path: joint {j!r} moves only massless links (M[{j}, {j}] = {d:.3g}): the mass "
                "matrix M(q) is singular; give the links it carries mass and inertia, or lock it"
            )
    raise ValueError(
        f"path: the mass matrix M(q0) is not positive definite (smallest eigenvalue "
        f"{eig[0]:.3g} kg m^2 at q0 = {np.asarray(q).tolist()})"
    )


def check_limits(q0: Any, lower: Any, upper: Any, joints: Sequence[str], where: str) -> None:
    """``q0`` within the URDF's joint limits ``[lower, upper]`` (rad or m).

    A joint with ``lower == upper`` has no limits (exporters write ``lower="0" upper="0"`` for
    "not set", e.g. example-robot-data's double pendulum).

    Raises
    ------
    ValueError
        ``"where: ..."`` naming the first joint outside its limits.
    """
    q = np.asarray(q0, dtype=float)
    lo, hi = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    for i, j in enumerate(joints):
        if lo[i] < hi[i] and not lo[i] <= q[i] <= hi[i]:
            raise ValueError(
                f"{where}: q0 of joint {j!r} = {q[i]:g} is outside its URDF limits "
                f"[{lo[i]:g}, {hi[i]:g}]"
            )
