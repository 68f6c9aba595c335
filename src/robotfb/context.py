"""The build context: what every block's constructor receives besides its options.

Every robot, observer and trajectory class is constructed the same way, ``cls(options,
context)``; a block reads from the context what it needs (an observer ``n``, ``dt`` and the
gains, a Kalman filter also the ``sensor``, a model-based observer the ``model``, a trajectory
defined relative to the initial pose ``x0``) and ignores the rest.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from robotfb.control.gains import Gains
    from robotfb.robots.base import Robot
    from robotfb.sim.sensing import Sensor


@dataclass(frozen=True)
class BuildContext:
    """The run's facts a block may need at construction (all optional; a block that needs a
    missing one raises ``ValueError``).

    Attributes
    ----------
    n : int
        Number of joints.
    dt : float
        Control sample period, s.
    gains : Gains or None
        The run's gains.
    sensor : Sensor or None
        The encoder model (quantization, noise, delay).
    model : Robot or None
        The controller's robot model.
    x0 : ndarray or None
        The initial task position (for trajectories relative to it), m.
    source : str or None
        Name of the configuration file, for messages.
    q0 : ndarray or None
        The initial joint configuration, rad (a controller's default gains and posture).
    """

    n: int = 0
    dt: float = 0.0
    gains: Gains | None = None
    sensor: Sensor | None = None
    model: Robot | None = None
    x0: Any = None
    source: str | None = None
    q0: Any = None
