"""Defaults that make an arbitrary arm URDF track with no configuration.

The paper gives one robot (planar2) and its gains; for a URDF robot these values are chosen
here, each an explicit, documented default shown in the run's settings (``robot defaults``):

- **gripper fingers locked**: joints named like ``finger``, ``gripper``, ``jaw``, ``knuckle``,
  ``claw`` or ``thumb``, two or more leaf joints sharing one parent (a two-finger gripper), and
  everything below them, are locked at their neutral position (:func:`finger_joints`);
- **end-effector frame**: the frame whose name says ``tcp``, else ``tool``, ``flange``,
  ``eef``/``ee_link``/``end_effector``, on the arm (never on a finger); without one, the last
  link carried by the last arm joint, where the arm's chain ends before the gripper
  (:func:`default_frame`);
- **q0**: the neutral configuration when it lies inside the joint limits and
  ``cond(J) <= Q0_MAX_COND``; otherwise the best of ``Q0_SAMPLES`` points of an unscrambled
  Halton sequence over the joint ranges shrunk by ``Q0_MARGIN`` at each end, by
  ``log cond(J) + Q0_CENTER_WEIGHT * mean(((q - qc) / half range)^2)`` with ``qc`` the range's
  centre (:func:`default_q0`; deterministic);
- **Kc** (per joint): ``KC_RATE * diag M(q0)``: the r dynamics of (40), ``M r' = -Kc r + ...``,
  then have the same rate ``KC_RATE`` = 10 1/s on every joint, as the paper's Kc = 10 on planar2
  has roughly (its M is of order 1 kg m^2); the paper's scalar would be a 1e5 rad/s pole on a
  1e-4 kg m^2 wrist (:func:`default_Kc`);
- **substeps** of the plant integrator: the stiffest plant pole ``lambda_p``, the largest
  generalised eigenvalue of ``(Fd, M(q0))`` (viscous friction over inertia), must satisfy
  ``lambda_p dt / substeps <= RK4_STEP`` (RK4 is stable up to 2.785 on the negative real axis)
  (:func:`stiffness`).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from robotfb.robots.base import Array

FINGER = re.compile(r"finger|gripper|jaw|knuckle|claw|thumb", re.IGNORECASE)
#: frame-name patterns in order of preference
FRAME_PATTERNS: tuple[tuple[str, re.Pattern[str]], ...] = (
    ("a TCP", re.compile(r"tcp", re.IGNORECASE)),
    ("a tool", re.compile(r"tool", re.IGNORECASE)),
    ("a flange", re.compile(r"flange", re.IGNORECASE)),
    ("an end-effector", re.compile(r"eef|ee_link|end_?effector|(^|_)ee($|_)", re.IGNORECASE)),
)
Q0_MAX_COND = 100.0
Q0_SAMPLES = 512
Q0_MARGIN = 0.15
Q0_CENTER_WEIGHT = 0.3
Q0_RANGE = math.pi  # half range used for joints without (finite) limits, rad
KC_RATE = 10.0  # 1/s
RK4_STEP = 2.0  # lambda h per RK4 step, below RK4's stability limit 2.785
CLOSED_LOOP_STEP = 1.0  # lambda_c dt beyond which the sampled controller cannot follow r


# ---------------------------------------------------------------------------------------------
# model structure: fingers and frames


def _children(model: Any) -> dict[int, list[int]]:
    out: dict[int, list[int]] = {i: [] for i in range(model.njoints)}
    for j in range(1, model.njoints):
        out[int(model.parents[j])].append(j)
    return out


def finger_joints(model: Any) -> list[str]:
    """Names of the gripper joints of a Pinocchio model (see the module docstring).

    Nothing is returned when locking them would leave fewer than two joints.
    """
    kids = _children(model)
    names = list(model.names)
    fingers: set[int] = set()
    for j in range(1, model.njoints):
        if FINGER.search(names[j]):
            fingers.add(j)
        leaves = [c for c in kids[j] if not kids[c]]
        if len(leaves) >= 2:  # two or more leaf joints on one parent: a gripper's fingers
            fingers.update(leaves)
    # everything below a finger is a finger
    stack = list(fingers)
    while stack:
        j = stack.pop()
        for c in kids[j]:
            if c not in fingers:
                fingers.add(c)
                stack.append(c)
    if model.njoints - 1 - len(fingers) < 2:
        return []
    return [names[j] for j in sorted(fingers)]


def _depth(model: Any, j: int) -> int:
    d = 0
    while j:
        j = int(model.parents[j])
        d += 1
    return d


def default_frame(model: Any, locked: list[str]) -> tuple[str, str]:
    """The end-effector frame of a Pinocchio model (before locking) and why it was chosen.

    Returns
    -------
    name, reason : str, str
    """
    lock_ids = {model.getJointId(n) for n in locked}
    finger_ids = set(lock_ids)
    kids = _children(model)
    stack = list(lock_ids)
    while stack:
        for c in kids[stack.pop()]:
            finger_ids.add(c)
            stack.append(c)
    arm = [j for j in range(1, model.njoints) if j not in finger_ids]
    frames = list(model.frames)
    on_arm = [
        (i, f)
        for i, f in enumerate(frames)
        if int(f.parentJoint) not in finger_ids
        and int(f.parentJoint) != 0
        and not FINGER.search(f.name)
    ]
    for label, pat in FRAME_PATTERNS:
        hits = [(i, f) for i, f in on_arm if pat.search(f.name)]
        if hits:
            # the deepest such frame, the last one in the file among equals
            _, f = max(hits, key=lambda h: (_depth(model, int(h[1].parentJoint)), h[0]))
            return f.name, f"named as {label} frame"
    last = max(arm, key=lambda j: (_depth(model, j), j))
    body = [f for f in frames if int(f.parentJoint) == last and str(f.type) == "BODY"]
    plain = [f for f in body if not FINGER.search(f.name)]
    # the last link the arm's last joint carries (fixed children included: a tip link), not a
    # gripper's; a link named like a finger only when there is no other
    name = (plain or body)[-1].name if body else frames[-1].name
    return name, (
        f"the last link carried by the last arm joint {model.names[last]!r} (no tool/TCP frame "
        "named)"
    )


def frame_id(model: Any, name: str) -> int:
    """The id of frame ``name``, preferring a link (BODY) frame when a joint has the same name
    (e.g. a link and a joint both called ``gripper``)."""
    import pinocchio as pin

    for ftype in (pin.FrameType.BODY, pin.FrameType.OP_FRAME):
        ids = [i for i, f in enumerate(model.frames) if f.name == name and f.type == ftype]
        if ids:
            return ids[0]
    return int(model.getFrameId(name))


# ---------------------------------------------------------------------------------------------
# initial configuration


def joint_box(model: Any, margin: float = Q0_MARGIN) -> tuple[Array, Array]:
    """Joint ranges shrunk by ``margin`` of their width at each end (rad or m); joints without
    finite limits get ``[-Q0_RANGE, Q0_RANGE]`` around zero."""
    lo = np.asarray(model.lowerPositionLimit, float).copy()
    hi = np.asarray(model.upperPositionLimit, float).copy()
    bad = ~np.isfinite(lo) | ~np.isfinite(hi) | (hi <= lo) | (hi - lo > 4 * math.pi)
    lo[bad], hi[bad] = -Q0_RANGE, Q0_RANGE
    w = hi - lo
    return lo + margin * w, hi - margin * w


def default_q0(
    model: Any, jac: Any, max_cond: float = Q0_MAX_COND, samples: int = Q0_SAMPLES
) -> tuple[Array, str]:
    """A well-conditioned initial configuration and how it was chosen.

    Parameters
    ----------
    model : pinocchio.Model
        The (reduced) model; its position limits bound the search.
    jac : callable
        ``jac(q)`` -> the task Jacobian at ``q``.
    """
    import pinocchio as pin

    from robotfb.robots.linalg import condition

    q_n = pin.neutral(model)
    lo_all = np.asarray(model.lowerPositionLimit, float)
    hi_all = np.asarray(model.upperPositionLimit, float)
    inside = bool(np.all((q_n >= lo_all) | ~np.isfinite(lo_all))) and bool(
        np.all((q_n <= hi_all) | ~np.isfinite(hi_all))
    )
    c_n = condition(jac(q_n))
    if inside and c_n <= max_cond:
        return q_n.copy(), f"neutral configuration (cond(J) = {c_n:.3g})"
    from scipy.stats import qmc

    lo, hi = joint_box(model)
    centre, half = (lo + hi) / 2, (hi - lo) / 2
    pts = lo + (hi - lo) * qmc.Halton(d=model.nq, scramble=False).random(samples + 1)[1:]
    best, best_score, best_cond = pts[0], math.inf, math.inf
    for q in pts:
        c = condition(jac(q))
        score = math.log(c) + Q0_CENTER_WEIGHT * float(np.mean(((q - centre) / half) ** 2))
        if score < best_score:
            best, best_score, best_cond = q, score, c
    why = "outside the joint limits" if not inside else f"cond(J) = {c_n:.3g} > {max_cond:g}"
    return best.copy(), (
        f"neutral configuration rejected ({why}): the best-conditioned of {samples} Halton "
        f"points inside the joint limits (cond(J) = {best_cond:.3g})"
    )


def dead_rows(jac: Any, nq: int, lo: Array, hi: Array, samples: int = 16) -> list[int]:
    """Rows of the task Jacobian that are zero at every one of ``samples`` Halton points."""
    from scipy.stats import qmc

    pts = lo + (hi - lo) * qmc.Halton(d=nq, scramble=False).random(samples + 1)[1:]
    peak = np.max([np.abs(jac(q)).max(axis=1) for q in pts], axis=0)
    return [i for i, p in enumerate(peak) if p < 1e-9]


# ---------------------------------------------------------------------------------------------
# gains and integration


def default_Kc(M: Array) -> Array:
    """Per-joint ``Kc = KC_RATE diag M(q0)``, N m s/rad (see the module docstring)."""
    return KC_RATE * np.diag(M).copy()


@dataclass(frozen=True)
class Stiffness:
    """The fastest poles of a run and what they need."""

    plant_pole: float  # 1/s, largest eigenvalue of M^-1 Fd
    plant_joint: int  # 0-based joint dominating that mode
    loop_pole: float  # 1/s, largest eigenvalue of M^-1 Kc
    loop_joint: int
    substeps_needed: int
    notes: list[str] = field(default_factory=list)


def _gen_eig(A: Array, M: Array) -> tuple[float, int]:
    from scipy.linalg import eigh

    w, V = eigh(A, M)
    k = int(np.argmax(w))
    return float(max(w[k], 0.0)), int(np.argmax(np.abs(V[:, k])))


def stiffness(M: Array, Fd: Array, Kc: Array, dt: float) -> Stiffness:
    """Plant pole (``Fd`` over ``M``) and closed-loop pole (``Kc`` over ``M``) at one
    configuration, and the RK4 substeps the plant pole needs at sample period ``dt`` (s)."""
    lp, jp = _gen_eig(np.asarray(Fd, float), M)
    lc, jc = _gen_eig(np.diag(np.asarray(Kc, float)), M)
    need = max(1, math.ceil(lp * dt / RK4_STEP - 1e-12))
    return Stiffness(lp, jp, lc, jc, need)


def substeps_message(st: Stiffness, dt: float, substeps: int, names: list[str]) -> str | None:
    """Why the plant integration with ``substeps`` per sample is unstable, or None."""
    if st.plant_pole * dt / substeps <= 2.785:
        return None
    return (
        f"joint {names[st.plant_joint]!r}: plant pole Fd/M = {st.plant_pole:.3g} rad/s needs "
        f"[simulation] substeps >= {st.substeps_needed} at dt = {dt:g} s (RK4 is unstable "
        f"beyond lambda h = 2.785; substeps = {substeps} gives {st.plant_pole * dt / substeps:.3g})"
    )


def loop_message(st: Stiffness, dt: float, names: list[str]) -> str | None:
    """A note when ``Kc / M dt`` is large, or None.

    Not a verdict: the plant's damping and the observer change what the sampled loop does (the
    xArm7 with the scalar Kc = 10, Kc/M dt = 73, still converges with its 2 N m s/rad wrist
    damping), so the note is shown only as a likely reason when a run stops.
    """
    if st.loop_pole * dt <= CLOSED_LOOP_STEP:
        return None
    return (
        f"joint {names[st.loop_joint]!r}: Kc/M = {st.loop_pole:.3g} rad/s at dt = {dt:g} s "
        f"(Kc/M dt = {st.loop_pole * dt:.3g} > {CLOSED_LOOP_STEP:g}), the sampled r dynamics of "
        f"(40) may not follow; scale Kc by M (omit [gains] Kc for Kc = {KC_RATE:g} diag M(q0)) "
        f"or use dt <= {CLOSED_LOOP_STEP / st.loop_pole:.2g} s"
    )


# ---------------------------------------------------------------------------------------------
# the run configuration with the robot's defaults made explicit


def _sig(x: float, digits: int = 3) -> float:
    return float(f"{x:.{digits}g}")


def resolve(cfg: Any, plant: Any, model: Any) -> tuple[Any, dict[str, str]]:
    """``cfg`` with every value chosen here written into it, and a note per chosen value.

    Only robots with ``auto_defaults = True`` (URDF robots) get defaults; values the
    configuration sets are kept. The returned configuration builds the same run when given
    explicitly (``robotfb config`` prints it).

    Parameters
    ----------
    cfg : robotfb.config.RunConfig
    plant, model : Robot
        The simulated robot and the controller's model, built from ``cfg``.

    Returns
    -------
    cfg, notes : RunConfig, dict
        ``notes`` maps a setting to how it was chosen; ``warning`` says that RK4 is unstable on
        the plant's own damping at these substeps, ``if the run stops`` a likely reason (a fast
        Kc/M against dt) shown when a run stops.
    """
    notes: dict[str, str] = dict(getattr(plant, "defaults", {}) or {})
    if not getattr(plant, "auto_defaults", False):
        return cfg, notes
    robot: dict[str, Any] = {}  # the values chosen here, per section (the rest is kept as is)
    given = cfg.robot.options
    if "q0" in notes and "q0" not in given:
        robot["q0"] = [float(x) for x in plant.default_q0()]
    if "end-effector frame" in notes and "frame" not in given:
        robot["frame"] = plant.frame
    if "axes" in notes and "axes" not in given:
        robot["axes"] = "".join(plant.task_labels)
    if "locked_joints" not in given and getattr(plant, "locked_joints", None) is not None:
        robot["locked_joints"] = list(plant.locked_joints)
    q0 = plant.default_q0() if cfg.initial.q0 is None else np.asarray(cfg.initial.q0, float)
    if q0.shape != (plant.n,):
        return cfg, notes  # reported by build
    M = np.asarray(model.mass(q0), float)
    gains: dict[str, Any] = {}
    if "Kc" not in cfg.gains.model_fields_set:
        gains["Kc"] = tuple(_sig(k) for k in default_Kc(M))
        notes["Kc"] = (
            f"{KC_RATE:g} 1/s x diag M(q0) per joint (the paper's scalar Kc = 10 is for planar2)"
        )
    Kc = np.broadcast_to(np.asarray(gains.get("Kc", cfg.gains.Kc), float), (plant.n,))
    dt = cfg.simulation.dt
    Mp = np.asarray(plant.mass(q0), float)
    st = stiffness(Mp, np.asarray(plant.Fd, float), Kc, dt)
    names = (
        list(plant.model.names)[1:]
        if hasattr(plant, "model")
        else [f"q{i + 1}" for i in range(plant.n)]
    )
    sim: dict[str, Any] = {}
    if "substeps" not in cfg.simulation.model_fields_set:
        sim["substeps"] = st.substeps_needed
        notes["substeps"] = (
            f"{st.substeps_needed}: the stiffest plant pole (Fd over M) is {st.plant_pole:.3g} "
            f"rad/s at joint {names[st.plant_joint]!r}; RK4 substeps keep lambda dt / substeps "
            f"<= {RK4_STEP:g}"
        )
    warn = substeps_message(st, dt, int(sim.get("substeps", cfg.simulation.substeps)), names)
    if warn:
        notes["warning"] = warn  # RK4 on the plant's own damping is unstable: certain
    hint = loop_message(st, dt, names)
    if hint:
        notes["if the run stops"] = hint  # a likely reason, not a verdict
    # only the sections with chosen values are copied, with those values (already valid:
    # computed here), instead of dumping and validating the whole configuration again
    update = {
        key: getattr(cfg, key).model_copy(update=vals)
        for key, vals in (("robot", robot), ("gains", gains), ("simulation", sim))
        if vals
    }
    return (cfg.model_copy(update=update) if update else cfg), notes


_CONTINUOUS = re.compile(r"""type\s*=\s*(["'])continuous\1""")


def continuous_as_revolute(text: str) -> str | None:
    """The URDF ``text`` with its continuous joints made revolute, or None if it has none.

    A continuous joint is a revolute joint without limits; Pinocchio represents it by
    ``(cos q, sin q)`` (two configuration coordinates for one velocity), which the task-space
    loop does not support. As a revolute joint its configuration is the angle itself and its
    dynamics are the same.
    """
    out, k = _CONTINUOUS.subn('type="revolute"', text)
    return out if k else None


def rename_joints_named_like_links(
    text: str, joints: tuple[str, ...] | list[str]
) -> tuple[str, dict[str, str]]:
    """The URDF ``text`` with each of ``joints`` that shares its name with a link renamed
    ``NAME_joint`` (in ``<joint name=...>`` and ``<mimic joint=...>``), and the renames."""
    links = set(re.findall(r"""<link\s+name\s*=\s*["']([^"']+)["']""", text))
    renamed: dict[str, str] = {}
    for j in joints:
        if j not in links:
            continue
        new = f"{j}_joint"
        while new in links:
            new += "_"
        esc = re.escape(j)
        text = re.sub(rf"""(<joint\s+name\s*=\s*["']){esc}(["'])""", rf"\g<1>{new}\g<2>", text)
        text = re.sub(rf"""(<mimic\s+joint\s*=\s*["']){esc}(["'])""", rf"\g<1>{new}\g<2>", text)
        renamed[j] = new
    return text, renamed
