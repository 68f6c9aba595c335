"""Any fixed-base URDF robot through Pinocchio.

Dynamics (12) from Pinocchio: ``M`` by CRBA, ``Vm`` by ``computeCoriolisMatrix`` (the
Christoffel form, so Property 4 holds), ``G`` by ``computeGeneralizedGravity``, the plant by ABA.
These methods are the reference engine; the default compiled engine evaluates the same
quantities with :mod:`robotfb.robots.tree` on arrays extracted from this Pinocchio model.
Pinocchio's ABA ignores the URDF's joint damping, so it is applied here as the viscous friction
``Fd`` of (12), in the plant and in the controller's model (``friction`` overrides it).

Task coordinates of the end-effector frame (Jacobians in ``LOCAL_WORLD_ALIGNED``, ``Jdot`` from
``computeJointJacobiansTimeVariation`` / ``getFrameJacobianTimeVariation``):

- ``planar``: two chosen Cartesian axes of the frame origin (planar chains), m;
- ``position``: the frame origin in 3-D, m;
- ``pose``: position and orientation; ``x = [p; log3(R0^T R)]`` (the rotation vector relative to
  the orientation R0 at the robot's q0, far from the log map's singularity at pi) and the
  orientation error is the SO(3) log map ``log3(Rd R^T)`` (world frame), with the angular
  velocity as its rate;
- ``auto`` (default): planar for 2 joints, position for 3 to 5, pose for 6 or more.

With more joints than task coordinates ``J^{-1}`` is replaced by the damped pseudo-inverse
``J^T (J J^T + lambda^2 I)^{-1}`` (the paper's theorem assumes a square J); fewer joints than
task coordinates is an error.
"""

from __future__ import annotations

import math
from functools import cached_property
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from robotfb.robots import defaults, validate
from robotfb.robots.base import Array, RobotBase
from robotfb.validators import TwoAxes


class UrdfOptions(BaseModel):
    """Options of a URDF robot."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    path: str = Field(..., description="URDF file")
    urdf_file: tuple[str, str] | None = Field(
        None,
        description="(path, text) of the URDF as read when the configuration was loaded "
        "(robotfb.config_files.self_contained); the run uses this text, so it needs no file "
        "system; not written by robotfb config",
    )
    frame: str | None = Field(
        None,
        description="end-effector frame; default: a tcp/tool/flange/eef frame, else the link "
        "where the arm's chain ends before the gripper (robots.defaults)",
    )
    task: Literal["auto", "planar", "position", "pose"] = Field("auto", description="task mode")
    axes: TwoAxes = Field("xz", description="planar task: the two Cartesian axes, e.g. 'xz'")
    q0: tuple[float, ...] | None = Field(
        None,
        description="initial joints, rad; default: neutral if well-conditioned and inside the "
        "limits, else a deterministic well-conditioned pose (robots.defaults)",
    )
    friction: float | tuple[float, ...] | None = Field(
        None, description="viscous friction Fd, N m s/rad; default: the URDF joint damping"
    )
    gravity: tuple[float, float, float] = Field(
        (0.0, 0.0, -9.81), description="gravity vector in the world frame, m/s^2"
    )
    mass_scale: float = Field(1.0, gt=0, description="scale every link's mass and inertia")
    payload: float = Field(0.0, ge=0, description="point mass added at the end-effector, kg")
    damping: float = Field(1e-3, ge=0, description="lambda of the damped pseudo-inverse")
    name: str | None = Field(None, description="display name (default: the file name)")
    balance_inertia: bool = Field(False, description="MuJoCo's balanceinertia (robots.validate)")
    locked_joints: tuple[str, ...] | None = Field(
        None,
        description="joints locked at their neutral position; default: the gripper fingers "
        "(robots.defaults); [] keeps every joint",
    )


class UrdfRobot(RobotBase):
    """A URDF robot through Pinocchio (CRBA, Coriolis matrix, gravity, ABA, frame Jacobians)."""

    description = "any fixed-base URDF through Pinocchio (--robot urdf:PATH)"
    Options = UrdfOptions
    #: run defaults under the user's configuration: a trajectory relative to the initial pose
    #: (the paper's is planar) and the observer started at rest at the first reading
    run_defaults: dict[str, Any] = {  # noqa: RUF012
        "trajectory": {"name": "circle"},
        "initial": {"observer_init": "at-rest"},
        "simulation": {"duration": 20.0},
    }
    #: Kc scaled by M(q0) and plant substeps from the stiffest pole, unless configured
    #: (robotfb.robots.defaults)
    auto_defaults = True

    def __init__(
        self, options: UrdfOptions | None = None, context: Any = None, **kwargs: Any
    ) -> None:
        import pinocchio as pin

        opts = options if options is not None else self.Options(**kwargs)
        self.options = opts
        self._pin = pin
        validate.check_urdf_options(opts)
        path = Path(opts.path).expanduser()
        text = self._text(opts, path)
        # the mimic check waits for the locked joints (gripper fingers are locked by default)
        self.defaults: dict[str, str] = {}
        raw = None if text is None else text.encode()
        facts = validate.check_urdf_file(path, raw, opts.balance_inertia)
        if facts.balanced_text is not None:  # [robot] balance_inertia (robots.validate)
            text, self.defaults["balance_inertia"] = facts.balanced_text, "; ".join(facts.balanced)
        chatter: list[str] = []
        try:
            with validate.capture_stderr() as chatter:  # urdfdom prints its errors on fd 2
                if text is None:
                    model = pin.buildModelFromUrdf(str(path))
                else:
                    model = pin.buildModelFromXML(text)
        except Exception as exc:  # Pinocchio raises ValueError/RuntimeError on bad XML
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            said = validate.parser_message("".join(chatter))
            why = f"the URDF parser says: {said}" if said else first
            raise ValueError(f"path: {path} is not a valid URDF: {why}") from None
        said = validate.parser_message("".join(chatter))
        if said is not None:
            raise ValueError(
                f"path: {path} is not a valid URDF: the URDF parser could not read it ({said})"
            )
        locked = opts.locked_joints
        if locked is None:
            locked = tuple(defaults.finger_joints(model))
            if locked:
                self.defaults["locked joints"] = (
                    f"{', '.join(locked)}: gripper fingers, locked at neutral by default "
                    "([robot] locked_joints = [] keeps them)"
                )
        self.locked_joints = locked
        missing = [j for j in locked if not model.existJointName(j)]
        if missing:
            raise ValueError(
                f"locked_joints: no joint {missing[0]!r} in {path.name} "
                f"(joints: {', '.join(list(model.names)[1:])})"
            )
        if locked and set(list(model.names)[1:]) <= set(locked):
            raise ValueError(f"locked_joints: lock every movable joint of {path.name}")
        validate.check_mimic(facts, locked, path.name)
        frame = opts.frame
        if frame is None:
            frame, why = defaults.default_frame(model, list(locked))
            self.defaults["end-effector frame"] = f"{frame}: {why}"

        def xml() -> str:  # the carried text, else the file's (only read when needed)
            return text if text is not None else path.read_text(encoding="utf-8")

        if locked:
            model = self._reduce(model, locked, xml)
        if model.nq != model.nv:
            revolute = defaults.continuous_as_revolute(xml())
            if revolute is not None:
                with validate.capture_stderr():  # the same file: its chatter was read above
                    model = pin.buildModelFromXML(revolute)
                self.defaults["continuous joints"] = (
                    "made revolute (the angle as coordinate; same dynamics)"
                )
                if locked:
                    model = self._reduce(model, locked, lambda: revolute)
        if model.nq != model.nv:
            raise ValueError(
                f"path: {path.name} has joints whose configuration is not one angle "
                f"(nq = {model.nq}, nv = {model.nv}; e.g. continuous joints); not supported"
            )
        if model.nv == 0:
            raise ValueError(f"path: {path.name} has no movable joint")
        self.name = opts.name or path.stem
        self.path = path
        self.n = n = model.nv
        model.gravity.linear = np.asarray(opts.gravity, float)
        if opts.mass_scale != 1.0:
            for i in range(1, model.njoints):
                inr, s = model.inertias[i], opts.mass_scale
                model.inertias[i] = pin.Inertia(inr.mass * s, inr.lever, inr.inertia * s)
        names = [f.name for f in model.frames]
        if not model.existFrame(frame):
            raise ValueError(
                f"frame: no frame {frame!r} in {path.name} (frames: {', '.join(names)})"
            )
        self.frame = frame
        self.fid = defaults.frame_id(model, frame)
        if opts.payload > 0:
            f = model.frames[self.fid]
            model.appendBodyToJoint(
                f.parentJoint,
                pin.Inertia(opts.payload, f.placement.translation, np.zeros((3, 3))),
                pin.SE3.Identity(),
            )
        self.model = model
        self.data = model.createData()
        task = opts.task
        if task == "auto":
            task = "planar" if n == 2 else ("position" if n < 6 else "pose")
        self.task = task
        if task == "planar":
            self._rows = ["xyz".index(a) for a in opts.axes]
            self.task_labels = tuple(opts.axes)
        elif task == "position":
            self._rows = [0, 1, 2]
            self.task_labels = ("x", "y", "z")
        else:
            self._rows = list(range(6))
            self.task_labels = ("x", "y", "z", "rx", "ry", "rz")
        self.m = len(self._rows)
        if n < self.m:
            raise ValueError(
                f"task: {path.name} has {n} joints, fewer than the {self.m} coordinates of the "
                f"{task!r} task"
            )
        self.redundant = n > self.m
        if opts.friction is None:
            fd = np.asarray(model.damping, float).copy()
            self.friction_source = "URDF joint damping"
        else:
            if isinstance(opts.friction, tuple) and len(opts.friction) not in (1, n):
                raise ValueError(
                    f"friction: has {len(opts.friction)} values, {path.name} has {n} joints"
                )
            fd = np.broadcast_to(np.asarray(opts.friction, float), (n,)).copy()
            self.friction_source = "[robot] friction"
        self.Fd = np.diag(fd)
        self._fd = fd
        self._lower = np.tril_indices(n, -1)
        self._lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        lim = np.asarray(model.effortLimit, float).copy()
        self.effort_limit = np.where(lim > 0, lim, np.inf)  # 0 in a URDF means "no limit"
        if opts.q0 is not None and len(opts.q0) != n:
            raise ValueError(f"q0: has {len(opts.q0)} values, {path.name} has {n} joints")
        #: joint names and position limits (rad or m) of the URDF, per coordinate
        self.joint_names = tuple(list(model.names)[1:])
        self.position_limits = (
            np.asarray(model.lowerPositionLimit, float).copy(),
            np.asarray(model.upperPositionLimit, float).copy(),
        )
        if opts.q0 is not None:
            self._q0 = np.asarray(opts.q0, float)
            from robotfb.robots.linalg import condition

            if condition(self._task_jacobian(self._q0)) > 1e12:
                self._check_rows()
        else:
            self._check_rows()
            self._q0, why = defaults.default_q0(model, self._task_jacobian)
            self.defaults["q0"] = why
        validate.check_limits(self._q0, *self.position_limits, self.joint_names, "q0")
        validate.check_mass_matrix(self.mass(self._q0), self.joint_names, self._q0)
        # orientation coordinates are rotation vectors relative to the orientation at q0, so
        # that they stay far from the log map singularity at pi
        self._Rref = self._placement(self._q0).rotation.copy()

    @staticmethod
    def _text(opts: UrdfOptions, path: Path) -> str | None:
        """The URDF text carried by the configuration (``urdf_file`` of this ``path``), else
        None once ``path`` is checked to be a regular file (it is then read by Pinocchio)."""
        carried = opts.urdf_file
        if carried is not None and Path(carried[0]).expanduser() == path:
            return carried[1]
        if not path.exists():
            raise ValueError(f"path: no such URDF file: {path}")
        if not path.is_file():
            raise ValueError(f"path: {path} is not a regular file")
        return None

    def _reduce(self, model: Any, locked: tuple[str, ...], xml: Any) -> Any:
        """``model`` with the ``locked`` joints fixed at their neutral position.

        Pinocchio cannot lock a joint that has the name of a link (SO-100: joint and link
        ``gripper``); such joints are renamed ``NAME_joint`` in the XML first.
        """
        pin = self._pin
        try:
            return pin.buildReducedModel(
                model, [model.getJointId(j) for j in locked], pin.neutral(model)
            )
        except ValueError as exc:
            if "Several frames" not in str(exc):
                raise
        fixed, renamed = defaults.rename_joints_named_like_links(xml(), locked)
        with validate.capture_stderr():  # the same file: its chatter was read above
            model = pin.buildModelFromXML(fixed)
        if renamed:
            self.defaults["joint names"] = ", ".join(
                f"{a!r} locked as {b!r} (a link has the same name)" for a, b in renamed.items()
            )
        ids = [model.getJointId(renamed.get(j, j)) for j in locked]
        return pin.buildReducedModel(model, ids, pin.neutral(model))

    def _task_jacobian(self, q: Array) -> Array:
        pin = self._pin
        J6 = pin.computeFrameJacobian(self.model, self.data, q, self.fid, self._lwa)
        return J6[self._rows]

    def _check_rows(self) -> None:
        """A task coordinate no joint can move (zero Jacobian row at every q) is an error that
        names the coordinate and the planar axes that would work; with the default axes and
        exactly one pair that works, that pair is taken (stated in the robot defaults)."""
        lo, hi = defaults.joint_box(self.model, 0.0)
        dead = defaults.dead_rows(self._task_jacobian, self.n, lo, hi)
        if not dead:
            return
        labels = [self.task_labels[i] for i in dead]
        J_all = self._pin.computeFrameJacobian
        J_xyz = lambda q: J_all(self.model, self.data, q, self.fid, self._lwa)[:3]
        fixed = defaults.dead_rows(J_xyz, self.n, lo, hi)
        live = "".join(a for i, a in enumerate("xyz") if i not in fixed)
        pairs = [a + b for i, a in enumerate(live) for b in live[i + 1 :]]
        hint = (
            f"; axes that would work: {', '.join(repr(p) for p in pairs)}"
            if pairs and self.task == "planar"
            else (f"; the frame moves along {', '.join(live)} only" if live else "")
        )
        if (
            self.task == "planar"
            and len(pairs) == 1
            and "axes" not in self.options.model_fields_set
        ):
            # the default axes do not fit and exactly one pair does: take it, and say so
            self._rows = ["xyz".index(a) for a in pairs[0]]
            self.task_labels = tuple(pairs[0])
            self.defaults["axes"] = (
                f"{pairs[0]!r}: the default 'xz' has {', '.join(labels)}, which no joint moves"
            )
            return
        field = "axes" if self.task == "planar" else "task"
        raise ValueError(
            f"{field}: task coordinate{'s' if len(labels) > 1 else ''} {', '.join(labels)} of "
            f"frame {self.frame!r} cannot be moved by any joint (the Jacobian row is zero for "
            f"every q){hint}"
        )

    # -- task space ------------------------------------------------------------------------
    def _placement(self, q: Array) -> Any:
        pin = self._pin
        pin.forwardKinematics(self.model, self.data, q)
        return pin.updateFramePlacement(self.model, self.data, self.fid)

    def kinematics(self, q: Array) -> tuple[Array, Array]:
        """Task coordinates and their Jacobian (LOCAL_WORLD_ALIGNED) at ``q``."""
        pin = self._pin
        # computeFrameJacobian runs the kinematics and updates data.oMf[frame] itself
        J6 = pin.computeFrameJacobian(self.model, self.data, q, self.fid, self._lwa)
        M = self.data.oMf[self.fid]
        if self.task == "pose":
            x = np.concatenate([M.translation, pin.log3(self._Rref.T @ M.rotation)])
        else:
            x = M.translation[self._rows].copy()
        return x, J6[self._rows].copy()

    def jacobian_dot(self, q: Array, v: Array) -> Array:
        """``Jdot(q, v)`` of the task Jacobian (LOCAL_WORLD_ALIGNED)."""
        pin = self._pin
        pin.computeJointJacobiansTimeVariation(self.model, self.data, q, v)
        pin.updateFramePlacement(self.model, self.data, self.fid)
        dJ = pin.getFrameJacobianTimeVariation(self.model, self.data, self.fid, self._lwa)
        return dJ[self._rows].copy()

    def task_error(self, xd: Array, x: Array) -> Array:
        """``xd - x``; for the pose task the orientation part is ``log3(Rd R^T)`` with ``R =
        R0 exp3(x_rot)`` (:func:`robotfb.robots.tree_family.orientation_error`, the compiled
        loop's kernel)."""
        if self.task != "pose":
            return xd - x
        from robotfb.robots import tree_family

        f = np.ascontiguousarray
        R0 = f(self._Rref, dtype=float)
        R1, R2, rot = np.empty((3, 3)), np.empty((3, 3)), np.empty(3)
        tree_family.exp3(f(x[3:6], dtype=float), R1)
        Re = R0 @ R1
        tree_family.orientation_error(R0.ravel(), f(xd[3:6], dtype=float), Re, rot, R1, R2)
        return np.concatenate([xd[:3] - x[:3], rot])

    def task_solve(self, J: Array, b: Array) -> Array:
        """``J^{-1} b``, or the damped pseudo-inverse ``J^T (J J^T + lambda^2 I)^{-1} b`` for a
        redundant robot (:func:`robotfb.robots.tree_family.task_solve`, the compiled loop's
        kernel); raises ``numpy.linalg.LinAlgError`` when the matrix is exactly singular."""
        from robotfb.robots import tree_family

        J = np.ascontiguousarray(J, dtype=float)
        m, n = J.shape
        out, z = np.empty(n), np.zeros
        ok = tree_family.task_solve(
            self.options.damping**2, self.redundant, J, np.array(b, dtype=float), out,
            z((m, max(m, n))), z(m), z(m, dtype=np.int64), z((m, n)), z(4, dtype=np.int64),
        )  # fmt: skip
        if not ok:
            raise np.linalg.LinAlgError("Singular matrix")
        return out

    # -- dynamics ----------------------------------------------------------------------------
    def mass(self, q: Array) -> Array:
        """M(q) by CRBA (symmetrised), kg m^2."""
        M = self._pin.crba(self.model, self.data, q).copy()  # upper triangle filled
        M[self._lower] = M.T[self._lower]
        return M

    def coriolis(self, q: Array, v: Array) -> Array:
        """Vm(q, v) by Pinocchio's computeCoriolisMatrix (Christoffel form)."""
        return self._pin.computeCoriolisMatrix(self.model, self.data, q, v).copy()

    def gravity(self, q: Array) -> Array:
        """G(q) by computeGeneralizedGravity, N m."""
        return self._pin.computeGeneralizedGravity(self.model, self.data, q).copy()

    def forward_dynamics(self, q: Array, v: Array, tau: Array) -> Array:
        """q'' by ABA with the viscous friction Fd v subtracted from tau."""
        return self._pin.aba(self.model, self.data, q, v, tau - self._fd * v).copy()

    def default_q0(self) -> Array:
        """``[robot] q0``, else Pinocchio's neutral configuration."""
        return self._q0.copy()

    @cached_property
    def kernels(self) -> Any:
        """The compiled family kernels of :mod:`robotfb.robots.tree_family`, or None when a
        joint or the frame is not supported by them (the run then takes the Python loop;
        checked once per robot)."""
        from robotfb.robots import tree_family

        return tree_family.KERNELS if unsupported_model(self) is None else None

    @cached_property
    def params(self) -> Any:
        """The kernels' parameter record (the model as flat arrays; read-only, extracted once
        per robot: the runs of a sweep share their robot, robotfb.sim.build.BuildCache)."""
        from robotfb.robots import tree_family

        return tree_family.params_of(self)

    def work(self) -> Any:
        """Scratch of the kernels for one run."""
        from robotfb.robots import tree_family

        return tree_family.work_of(self.params)

    def describe(self) -> dict[str, Any]:
        """Model parameters for the settings table."""
        out: dict[str, Any] = {
            "model": f"URDF {self.path} through Pinocchio",
            "joints": self.n,
            "end-effector frame": self.frame,
            "task": f"{self.task} ({', '.join(self.task_labels)})",
            "friction Fd [N m s/rad]": np.diag(self.Fd).tolist(),
            "friction from": self.friction_source,
            "gravity [m/s^2]": list(self.options.gravity),
            "effort limits [N m]": [
                x if math.isfinite(x) else "none" for x in self.effort_limit.tolist()
            ],
        }
        if self.locked_joints:
            out["locked joints"] = list(self.locked_joints)
        if self.options.mass_scale != 1.0:
            out["mass scale"] = self.options.mass_scale
        if self.options.payload:
            out["payload [kg]"] = self.options.payload
        if self.redundant:
            out["redundant"] = (
                f"J is {self.m}x{self.n}: damped pseudo-inverse (lambda = "
                f"{self.options.damping:g}) in place of J^-1; the paper's theorem assumes a "
                "square J"
            )
        return out


def unsupported_model(robot: Any) -> str | None:
    """Why the compiled kernels of :mod:`robotfb.robots.tree_family` cannot run ``robot``
    (:func:`robotfb.robots.tree.tree_of` cannot extract it, or a subclass overrides a model
    method), or None when they can."""
    from robotfb.robots import tree

    if not isinstance(robot, UrdfRobot):
        return f"{robot.name!r} is not a URDF robot"
    for meth in ("kinematics", "jacobian_dot", "task_error", "task_solve", "mass", "coriolis",
                 "gravity", "forward_dynamics"):  # fmt: skip
        if getattr(type(robot), meth) is not getattr(UrdfRobot, meth):
            return f"{type(robot).__name__} overrides {meth}"
    model = robot.model
    for i in range(1, model.njoints):
        kind = model.joints[i].shortname()
        if tree._joint(kind, model.joints[i]) is None:
            return f"joint {model.names[i]!r} is {kind} (fast path: revolute and prismatic)"
    parent = model.frames[robot.fid].parentJoint
    if parent == 0:
        return f"frame {robot.frame!r} is fixed to the base"
    return None
