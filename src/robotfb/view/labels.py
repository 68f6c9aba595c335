"""Readable names with units of configuration keys and metrics: the one table used by every
figure, table and report.

``label("simulation.dt")`` is ``"sample period dt [s]"``; ``label("rms_abs_e_tail")`` is
``"RMS |e|, tail window [m]"``. Metrics of the task error ``|e|`` are in m for planar and
position tasks; for pose tasks the mixed norm (m and rad) is labelled as such and the split
metrics ``*_position`` (m) and ``*_orientation`` (rad) carry true units. A key absent from the
tables gets its description from the configuration schema (``"observer gain Ko1 of (24), 1/s"``
becomes ``"observer gain Ko1 of (24) [1/s]"``), else the key itself.
"""

from __future__ import annotations

from functools import cache

#: metric key -> (name, unit)
METRICS: dict[str, tuple[str, str]] = {
    "max_abs_e": ("max |e|", "m"),
    "final_abs_e": ("final |e|", "m"),
    "rms_abs_e_tail": ("RMS |e|, tail window", "m"),
    "rms_abs_e_transient": ("RMS |e|, 0-10 s", "m"),
    "rms_abs_e_rest": ("RMS |e| after 10 s", "m"),
    "max_abs_e_position": ("max |e| position", "m"),
    "final_abs_e_position": ("final |e| position", "m"),
    "rms_abs_e_tail_position": ("RMS |e| position, tail window", "m"),
    "max_abs_e_orientation": ("max |e| orientation", "rad"),
    "final_abs_e_orientation": ("final |e| orientation", "rad"),
    "rms_abs_e_tail_orientation": ("RMS |e| orientation, tail window", "rad"),
    "max_abs_qt": ("max |qt|", "rad"),
    "final_abs_qt": ("final |qt|", "rad"),
    "rms_velocity_error": ("RMS |qh' - q'|", "rad/s"),
    "max_velocity_error": ("max |qh' - q'|", "rad/s"),
    "max_abs_tau": ("max |tau_i|", "N m"),
    "rms_tau": ("RMS |tau|", "N m"),
    "tau_tv_per_s": ("torque variation TV(tau)/s", "N m/s"),
    "simulated_time": ("simulated time", "s"),
    "stop_time": ("stop time", "s"),
    "tail_window": ("tail window", "s"),
    "wall_time": ("wall time", "s"),
    "real_time_factor": ("real-time factor", "x"),
    "samples": ("samples", ""),
}
#: configuration key -> (name, unit), where a shorter name than the schema's reads better
KEYS: dict[str, tuple[str, str]] = {
    "simulation.dt": ("sample period dt", "s"),
    "simulation.duration": ("duration", "s"),
    "simulation.substeps": ("plant substeps per sample", ""),
    "gains.Kc": ("controller gain Kc", "1/s"),
    "gains.Ko1": ("observer gain Ko1", "1/s"),
    "gains.Ko2": ("observer gain Ko2", "1/s^2"),
    "gains.Ko3": ("observer gain Ko3", "rad/s^2"),
    "gains.alpha": ("alpha", "1/s"),
    "sensing.noise_std": ("encoder noise std", "rad"),
    "sensing.counts_per_rev": ("encoder counts per revolution", ""),
    "sensing.delay": ("measurement delay", "samples"),
    "sensing.seed": ("noise seed", ""),
    "actuation.torque_limit": ("torque limit", "N m"),
    "robot.payload": ("payload", "kg"),
    "trajectory.radius": ("trajectory radius", "m"),
    "trajectory.period": ("trajectory period", "s"),
    "initial.dq0": ("initial velocity q'(0)", "rad/s"),
    "initial.qh0": ("initial estimate qh(0)", "rad"),
    "robot.mass_scale": ("mass scale", ""),
    "observer.name": ("observer", ""),
    "trajectory.name": ("trajectory", ""),
    "trajectory.plane": ("trajectory plane", ""),
    "robot.locked_joints": ("locked joints", ""),
    "initial.observer_init": ("observer start", ""),
    "robot.name": ("robot", ""),
}
#: the |e| metrics whose norm mixes m and rad on a pose task
MIXED_ON_POSE = frozenset(
    ("max_abs_e", "final_abs_e", "rms_abs_e_tail", "rms_abs_e_transient", "rms_abs_e_rest")
)


def _join(name: str, unit: str) -> str:
    return f"{name} [{unit}]" if unit else name


@cache
def _schema_label(key: str) -> tuple[str, str] | None:
    """(name, unit) from the description of ``key`` in :class:`robotfb.config.RunConfig`."""
    from robotfb.config import RunConfig

    model = RunConfig
    parts = key.split(".")
    for i, part in enumerate(parts):
        field = model.model_fields.get(part)
        if field is None:
            return None
        if i == len(parts) - 1:
            desc = (field.description or "").split(";")[0].strip()
            if not desc:
                return None
            head, sep, tail = desc.rpartition(", ")
            if sep and tail and len(tail) <= 10 and " " not in tail.strip():
                return head, tail
            return desc, ""
        ann = field.annotation
        if not (isinstance(ann, type) and hasattr(ann, "model_fields")):
            return None
        model = ann
    return None


def unit(key: str, *, pose: bool = False) -> str:
    """The unit of a metric or configuration key (``""`` when it has none or is unknown);
    ``"m and rad"`` for the mixed |e| metrics of a pose task."""
    if key in METRICS:
        return "m and rad" if pose and key in MIXED_ON_POSE else METRICS[key][1]
    found = KEYS.get(key) or _schema_label(key)
    return found[1] if found else ""


#: the metrics of the window before / after the transient, whose names quote its default end
WINDOWED = ("rms_abs_e_transient", "rms_abs_e_rest")


def label(key: str, *, pose: bool = False, transient: float | None = None) -> str:
    """``"name [unit]"`` of a metric or configuration key (module docstring); ``transient``
    (s): the end of the transient the windowed metrics were computed with (default 10 s)."""
    if key in METRICS:
        name = METRICS[key][0]
        if transient is not None and key in WINDOWED:
            name = name.replace("10 s", f"{transient:g} s")
        if pose and key in MIXED_ON_POSE:
            return f"{name} (m and rad mixed)"
        return _join(name, METRICS[key][1])
    found = KEYS.get(key) or _schema_label(key)
    return _join(*found) if found else key


def is_pose(settings: dict) -> bool:
    """Whether a run's settings describe a pose task (position and orientation)."""
    task = str((settings.get("robot parameters") or {}).get("task", ""))
    return task.startswith("pose")
