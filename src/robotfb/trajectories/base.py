"""The Trajectory protocol: a desired task position and its analytic derivatives."""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]


@runtime_checkable
class Trajectory(Protocol):
    """Desired end-effector motion ``x_d(t)``; immutable.

    ``derivatives(t, order)`` returns ``(x_d, x_d', ..., x_d^(order))``; for a scalar ``t`` each
    has shape (n,), for an array ``t`` of shape (m,) each has shape (n, m). Units: m, m/s, ...
    """

    name: str
    n: int

    def derivatives(self, t: ArrayLike, order: int = 2) -> tuple[Array, ...]:
        """``x_d`` and its time derivatives up to ``order`` (at least 3 supported)."""
        ...

    def describe(self) -> dict[str, Any]:
        """Parameters for the settings table."""
        ...


class TrajectoryBase:
    """The optional features a trajectory may have, declared with their defaults.

    A trajectory class is constructed as ``cls(options, context)``: ``context`` (a
    :class:`~robotfb.context.BuildContext`) gives ``x0``, the initial task position, to
    trajectories defined relative to it.
    """

    name: str = "trajectory"
    n: int = 0
    #: the pydantic model of the trajectory's options, and the validated options
    Options: Any = None
    options: Any = None
    #: the initial task position the trajectory is relative to, or None
    x0: Array | None = None

    def check_workspace(self, model: Any, q0: Array) -> str | None:
        """Why the desired motion leaves ``model``'s workspace starting from ``q0``, or None
        (the default: not checked). The build calls it once."""
        return None


def position_axes(n: int) -> int:
    """Number of position coordinates of an n-dimensional task (2, 3, or 3 of 6)."""
    if n in (2, 3):
        return n
    if n == 6:
        return 3
    raise ValueError(f"this trajectory supports 2-, 3- and 6-D tasks (got {n})")


#: at most this many points of a path are checked for reachability
MAX_CHECKED = 400


def check_workspace(traj: Any, model: Any, q0: Array, times: Array) -> str | None:
    """Why ``traj`` leaves ``model``'s workspace, or None: inverse kinematics
    (``model.inverse_kinematics``) at ``times`` (s; at most :data:`MAX_CHECKED` of them, evenly
    spread), each from the solution at the previous time, starting from ``q0`` (so the arm
    stays on one branch, as the tracking controller would)."""
    times = np.asarray(times, float)
    if times.size > MAX_CHECKED:
        times = times[np.linspace(0, times.size - 1, MAX_CHECKED).round().astype(int)]
    xs = traj.derivatives(times, 0)[0]
    q = np.asarray(q0, float).copy()
    for i, t in enumerate(times):
        x = xs[:, i]
        try:
            q = model.inverse_kinematics(x, q)
        except (ValueError, RuntimeError, np.linalg.LinAlgError) as exc:
            shown = np.array2string(x, precision=4, separator=", ")
            return (
                f"the path leaves the workspace of robot {model.name!r} at t = {t:.4g} s "
                f"(xd = {shown}): {exc}"
            )
    return None


def check_output(traj: Any, m: int, dt: float) -> str | None:
    """Why ``traj.derivatives`` cannot drive a run of ``m`` task coordinates, or None: at the
    times ``[0, dt]`` (s) it must return ``(xd, xd', xd'')``, each of shape ``(m, 2)``. A
    plugin returning other shapes was run on silently (its rows read as other coordinates)."""
    out = traj.derivatives(np.array([0.0, float(dt)]), 2)
    if not isinstance(out, tuple | list) or len(out) != 3:
        size = f" of length {len(out)}" if isinstance(out, tuple | list) else ""
        return (
            f"derivatives(t, 2) returned {type(out).__name__}{size}; expected the three "
            "arrays (xd, xd', xd'')"
        )
    for k, a in enumerate(out):
        shape = np.shape(a)
        if shape != (m, 2):
            return (
                f"derivatives(t, 2)[{k}] has shape {shape} at 2 times; expected ({m}, 2) for "
                f"{m} task coordinates"
            )
    return None
