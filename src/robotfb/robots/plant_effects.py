"""Effects of a real arm that the controller's model does not have: Coulomb friction, joint
position stops and rotor inertia (``[plant]``; every one off by default).

They act on the plant only: :class:`EffectsPlant` wraps the simulated robot in a robot family
(:data:`robotfb.kernels.Family`) of its own, with its own parameters and scratch, whose
forward dynamics (12) become::

    (M(q) + R) q'' = tau - Vm(q, q') q' - G(q) - Fd q' - tau_c(q') - tau_s(q, q')

- **Coulomb friction**, a smooth model (no stiction, no Stribeck effect):
  ``tau_c,i = Fc_i tanh(q'_i / v_s)``, ``Fc`` (N m) per joint (``[plant] coulomb``, or
  ``"urdf"``: the URDF joints' ``<dynamics friction=...>``), ``v_s`` (rad/s,
  ``coulomb_velocity``) the velocity below which it fades linearly (slope ``Fc / v_s``);
- **joint stops**, stiff-damped (Kelvin-Voigt) at the joint limits (the URDF's, or
  ``limit_lower`` / ``limit_upper``): beyond a limit ``l``, ``tau_s,i = k (q_i - l) + d q'_i``
  (``limit_stiffness`` N m/rad, ``limit_damping`` N m s/rad), zero inside. Each entry into a
  stop is counted (at the plant steps' start configurations) and reported in the run's
  settings with the deepest penetration;
- **rotor inertia** (reflected), ``R = diag(rotor_inertia)`` (kg m^2) added to M's diagonal.
  With it the dynamics are evaluated from the family's ``prepare``, ``mass``, ``bias`` and
  ``friction`` kernels and a Cholesky solve at every stage (one path for every family, the
  kernel set :data:`KERNELS_ROTOR`); without it (:data:`KERNELS`) the family's own ``accel``
  runs with the modified torque.

The energy ``E = 1/2 q'^T (M + R) q' + U(q) + sum 1/2 k (q_i - l)^2`` (in a stop) then obeys
``dE/dt = q'^T tau - q'^T Fd q' - q'^T tau_c - d sum q'_i^2`` (in a stop): the tests check this
balance. Actuator dynamics (bandwidth, rate limit) are :mod:`robotfb.sim.actuator`.
"""

from __future__ import annotations

import math
from collections import namedtuple
from typing import Any

import numpy as np

from robotfb.kernels import Family, kernel
from robotfb.robots.base import Array
from robotfb.robots.kernel_methods import KernelMethods
from robotfb.robots.linalg import cholesky_solve

#: ``fam``/``inner``: the wrapped family and its parameters; ``fc`` (n, N m), ``vs`` (rad/s);
#: ``lo``, ``hi`` (n, rad; -inf/inf: no stop), ``ks``, ``ds``; ``rotor`` (n, kg m^2) and
#: ``use_rotor``
EffectsParams = namedtuple("EffectsParams", "fam inner fc vs lo hi ks ds rotor use_rotor")
#: ``inner``: the wrapped family's scratch; ``tau`` (n): the torque less the effects; ``qs``,
#: ``h``, ``f`` (n) and ``M`` (n, n): the rotor path's stage terms; ``beyond`` (n: 1 while the
#: joint is in a stop), ``events`` (n, int64: entries into a stop), ``depth`` (n, deepest
#: penetration, rad)
EffectsWork = namedtuple("EffectsWork", "inner tau qs h f M beyond events depth")


@kernel
def prepare(P, W, q):
    """The wrapped family's ``prepare``."""
    P.fam.prepare(P.inner, W.inner, q)


@kernel
def task(P, W, xd, x, e):
    """The wrapped family's ``task``."""
    P.fam.task(P.inner, W.inner, xd, x, e)


@kernel
def jacobian(P, W, J):
    """The wrapped family's ``jacobian``."""
    P.fam.jacobian(P.inner, W.inner, J)


@kernel
def near_singular(P, W, J, max_cond, info):
    """The wrapped family's ``near_singular``."""
    return P.fam.near_singular(P.inner, W.inner, J, max_cond, info)


@kernel
def solve(P, W, J, b, out):
    """The wrapped family's ``solve``."""
    return P.fam.solve(P.inner, W.inner, J, b, out)


@kernel
def jdot_w(P, W, v, w, out):
    """The wrapped family's ``jdot_w``."""
    P.fam.jdot_w(P.inner, W.inner, v, w, out)


@kernel
def mass(P, W, M):
    """``M(q) + R``."""
    P.fam.mass(P.inner, W.inner, M)
    for i in range(M.shape[0]):
        M[i, i] += P.rotor[i]


@kernel
def bias(P, W, v, w, out):
    """The wrapped family's ``bias``."""
    P.fam.bias(P.inner, W.inner, v, w, out)


@kernel
def friction(P, v, out):
    """``Fd v`` of the wrapped family (the viscous part; the effects are in :func:`accel`)."""
    P.fam.friction(P.inner, v, out)


@kernel
def effect_torque(fc, vs, lo, hi, ks, ds, q, dq, v, tau, out):
    """``out = tau - tau_c(v) - tau_s(q + dq, v)`` (N m): Coulomb ``fc tanh(v / vs)`` and the
    stops ``ks (x - l) + ds v`` beyond a limit ``l`` of ``lo``, ``hi`` at ``x = q + dq``."""
    for i in range(v.size):
        t = tau[i]
        if fc[i] != 0.0:
            t -= fc[i] * math.tanh(v[i] / vs)
        x = q[i] + dq[i]
        if x > hi[i]:
            t -= ks * (x - hi[i]) + ds * v[i]
        elif x < lo[i]:
            t -= ks * (x - lo[i]) + ds * v[i]
        out[i] = t


@kernel
def base(P, W, q):
    """The wrapped family's ``base``; counts the entries into a stop at ``q``."""
    for i in range(q.size):
        pen = max(q[i] - P.hi[i], P.lo[i] - q[i])
        if pen > 0.0:
            if W.beyond[i] == 0.0:
                W.events[i] += 1
            W.beyond[i] = 1.0
            W.depth[i] = max(W.depth[i], pen)
        else:
            W.beyond[i] = 0.0
    P.fam.base(P.inner, W.inner, q)


@kernel
def _rotor_accel(P, W, q, dq, v, qdd):
    """q'' with the rotor inertia: ``(M + R)^{-1}`` (W.tau less the bias and friction) at
    ``q + dq`` from the family's prepare, mass, bias and friction kernels."""
    n = q.size
    for i in range(n):
        W.qs[i] = q[i] + dq[i]
    P.fam.prepare(P.inner, W.inner, W.qs)
    P.fam.mass(P.inner, W.inner, W.M)
    P.fam.bias(P.inner, W.inner, v, v, W.h)
    P.fam.friction(P.inner, v, W.f)
    for i in range(n):
        W.M[i, i] += P.rotor[i]
        W.tau[i] = W.tau[i] - W.h[i] - W.f[i]
    return cholesky_solve(W.M, W.tau, qdd)


@kernel
def accel(P, W, q, dq, v, tau, qdd):
    """q'' of the dynamics above without rotor inertia at ``(q + dq, v, tau)``: the family's
    own ``accel`` with the torque less the effects; False when M is not positive definite."""
    effect_torque(P.fc, P.vs, P.lo, P.hi, P.ks, P.ds, q, dq, v, tau, W.tau)
    return P.fam.accel(P.inner, W.inner, q, dq, v, W.tau, qdd)


@kernel
def accel_rotor(P, W, q, dq, v, tau, qdd):
    """q'' of the dynamics above with rotor inertia (:func:`_rotor_accel`); False when
    ``M + R`` is not positive definite."""
    effect_torque(P.fc, P.vs, P.lo, P.hi, P.ks, P.ds, q, dq, v, tau, W.tau)
    return _rotor_accel(P, W, q, dq, v, qdd)


# two kernel sets, so that the one without rotor inertia carries no branch to the rotor path
# (its presence alone made the driver's plant step several times slower: measured)
KERNELS = Family(
    prepare, task, jacobian, near_singular, solve, jdot_w, mass, bias, friction, base, accel
)
#: with rotor inertia
KERNELS_ROTOR = KERNELS._replace(accel=accel_rotor)


def urdf_coulomb(robot: Any) -> Array | None:
    """The URDF joints' ``<dynamics friction=...>`` (N m) of a URDF robot, or None."""
    model = getattr(robot, "model", None)
    for name in ("upperDryFrictionLimit", "friction"):
        value = getattr(model, name, None)
        if value is not None:
            return np.abs(np.asarray(value, float)).copy()
    return None


class EffectsPlant(KernelMethods):
    """The simulated robot ``inner`` with plant effects: its own kernels (:data:`KERNELS`),
    parameters and scratch; every other attribute is ``inner``'s.

    Parameters
    ----------
    inner : Robot
        The robot, with compiled kernels.
    coulomb : ndarray
        ``Fc`` per joint, N m.
    coulomb_velocity : float
        ``v_s`` of the smooth Coulomb model, rad/s.
    limits : (ndarray, ndarray) or None
        Lower and upper stops per joint, rad (None: no stops).
    stiffness, damping : float
        Of the stops, N m/rad and N m s/rad.
    rotor : ndarray
        Reflected rotor inertia per joint, kg m^2.
    sources : dict
        Where each value came from, for :meth:`describe`.
    """

    def __init__(self, inner: Any, coulomb: Array, coulomb_velocity: float,
                 limits: tuple[Array, Array] | None, stiffness: float, damping: float,
                 rotor: Array, sources: dict[str, str]) -> None:  # fmt: skip
        if inner.kernels is None:
            raise ValueError(
                f"robot {inner.name!r} has no compiled kernels (plant effects need them)"
            )
        n = inner.n
        lo, hi = (np.full(n, -np.inf), np.full(n, np.inf)) if limits is None else limits
        self.inner = inner
        self.kernels = KERNELS_ROTOR if np.any(np.asarray(rotor) != 0) else KERNELS
        self.params = EffectsParams(
            inner.kernels, inner.params, np.ascontiguousarray(coulomb, float),
            float(coulomb_velocity), np.ascontiguousarray(lo, float),
            np.ascontiguousarray(hi, float), float(stiffness), float(damping),
            np.ascontiguousarray(rotor, float), bool(np.any(np.asarray(rotor) != 0)),
        )  # fmt: skip
        self._limits = limits
        self._sources = sources

    def __getattr__(self, name: str) -> Any:
        return getattr(self.__dict__["inner"], name)

    def work(self) -> EffectsWork:
        """Scratch for one run (the wrapped robot's own, not shared with the controller's
        model)."""
        n = self.inner.n
        return EffectsWork(
            self.inner.work(), np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n),
            np.zeros((n, n)), np.zeros(n), np.zeros(n, dtype=np.int64), np.zeros(n),
        )  # fmt: skip

    def effects(self) -> dict[str, Any]:
        """The plant effects and their parameters (JSON-able)."""
        P = self.params
        out: dict[str, Any] = {}
        if np.any(P.fc != 0):
            out["Coulomb friction Fc [N m]"] = P.fc.tolist()
            out["Coulomb model"] = f"smooth: Fc tanh(q' / v_s), v_s = {P.vs:g} rad/s"
            out["Coulomb from"] = self._sources.get("coulomb", "[plant] coulomb")
        if self._limits is not None:
            out["joint stops [rad]"] = {"lower": P.lo.tolist(), "upper": P.hi.tolist()}
            out["stops from"] = self._sources.get("limits", "")
            out["stop model"] = (
                f"Kelvin-Voigt: k = {P.ks:g} N m/rad, d = {P.ds:g} N m s/rad beyond a limit"
            )
        if P.use_rotor:
            out["rotor inertia [kg m^2] (added to M's diagonal)"] = P.rotor.tolist()
        return out

    def describe(self) -> dict[str, Any]:
        """The wrapped robot's parameters and the plant effects."""
        key = "plant effects (not in the controller's model)"
        return {**self.inner.describe(), key: self.effects()}

    def run_report(self, W: EffectsWork) -> dict[str, Any]:
        """What the run's scratch ``W`` recorded: entries into the joint stops and the deepest
        penetration per joint (empty without stops)."""
        if self._limits is None:
            return {}
        return {
            "joint stop entries": W.events.tolist(),
            "deepest stop penetration [rad]": W.depth.round(9).tolist(),
        }


def from_config(section: Any, robot: Any, vec: Any, q0: Any = None) -> EffectsPlant | None:
    """The plant of a run: ``robot`` with the effects of ``section`` (a
    :class:`robotfb.config.PlantSection`), or None when none is on (the run then simulates
    ``robot`` itself, bit for bit as without the section).

    ``vec(value, field)`` broadcasts a scalar or per-joint value to the robot's joints.

    Raises
    ------
    ValueError
        ``"field: message"`` for a value the robot cannot take.
    """
    sources: dict[str, str] = {}
    if section.coulomb == "urdf":
        fc = urdf_coulomb(robot)
        if fc is None:
            raise ValueError(f'coulomb: "urdf" needs a URDF robot ({robot.name!r} has no URDF)')
        sources["coulomb"] = "URDF <dynamics friction>"
    else:
        fc = vec(section.coulomb, "coulomb")
        if np.any(fc < 0):
            raise ValueError(f"coulomb: must be >= 0 (got {fc.tolist()})")
    rotor = vec(section.rotor_inertia, "rotor_inertia")
    if np.any(rotor < 0):
        raise ValueError(f"rotor_inertia: must be >= 0 (got {rotor.tolist()})")
    limits = None
    if section.joint_limits:
        given = (section.limit_lower, section.limit_upper)
        own = robot.position_limits
        if any(g is None for g in given) and own is None:
            raise ValueError(
                f"joint_limits: robot {robot.name!r} has no joint limits: give limit_lower "
                "and limit_upper"
            )
        lo = vec(given[0], "limit_lower") if given[0] is not None else np.asarray(own[0], float)
        hi = vec(given[1], "limit_upper") if given[1] is not None else np.asarray(own[1], float)
        if np.any(lo >= hi):
            raise ValueError(f"limit_upper: must exceed limit_lower (got {lo.tolist()} and "
                             f"{hi.tolist()})")  # fmt: skip
        out = [] if q0 is None else np.flatnonzero((q0 < lo) | (q0 > hi))
        if len(out):  # the run would start inside a stop
            i = int(out[0])
            raise ValueError(
                f"limit_lower: q0[{i}] = {q0[i]:g} rad is outside the joint stops "
                f"[{lo[i]:g}, {hi[i]:g}] rad (the run would start inside a stop)"
            )
        limits = (lo, hi)
        sources["limits"] = (
            "[plant] limit_lower / limit_upper" if None not in given else
            "the robot's joint limits (URDF)" if all(g is None for g in given) else
            "[plant] and the robot's joint limits"
        )  # fmt: skip
    if not np.any(fc != 0) and limits is None and not np.any(rotor != 0):
        return None
    return EffectsPlant(robot, fc, section.coulomb_velocity, limits, section.limit_stiffness,
                        section.limit_damping, rotor, sources)  # fmt: skip
