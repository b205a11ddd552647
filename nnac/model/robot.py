"""The robot layer: a serial URDF arm in Pinocchio, its task coordinates and its ground-truth dynamics.

:class:`Robot` answers two kinds of question and keeps them apart, in two objects of their own
(:attr:`Robot.task_kinematics` and :attr:`Robot.ground_truth`), each with its own Pinocchio data;
a task is built from the first alone. The robot's methods answer both, for setup code and users:

* **Kinematics** (what a real controller knows): the task coordinates x(q) of the tool frame along the
  selected world axes (and for a pose task its orientation as a rotation vector), the task Jacobian
  J(q), its time derivative J̇(q, q̇) and its partial derivatives ∂J/∂q_k. Jacobians are the rows of
  Pinocchio's ``LOCAL_WORLD_ALIGNED`` frame Jacobian: the tool's linear (and angular) velocity in
  world axes.
* **Ground truth** (what only the simulated plant, setup and the diagnostics may use,
  :class:`nnac.model.ground_truth.GroundTruth`): M(q), C(q, q̇) (Pinocchio's Coriolis matrix, so that
  Ṁ − 2C is skew), g(q), joint friction, forward dynamics (ABA), and the Cartesian model of the
  paper's eq. 4 or Khatib's operational-space model.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pinocchio as pin

from nnac.checks import checked_path, finite_number, positive, shown
from nnac.exceptions import ConfigurationError, JointNotFoundError, TaskAxesError, UrdfError
from nnac.model import approach_axis, catalog, posture
from nnac.model.ground_truth import GroundTruth
from nnac.model.meshes import visual_meshes
from nnac.model.orientation import ORIENTATIONS, check_orientation
from nnac.model.pinocchio_model import build_model, build_visual_geometry, frame_id, neutral_value
from nnac.model.task_kinematics import TaskKinematics
from nnac.model.urdf import UrdfDescription, read_urdf

_AXIS_ROWS = {"x": 0, "y": 1, "z": 2}


def _forward(half: str, owner: type, name: str):
    """A method of :class:`Robot` that asks its ``half`` (attribute name) ``owner.name``."""

    def method(self, *args, **kwargs):
        return getattr(getattr(self, half), name)(*args, **kwargs)

    method.__name__, method.__doc__ = name, getattr(owner, name).__doc__
    method.__wrapped__ = getattr(owner, name)  # for help() and inspect.signature
    return method


class Robot:
    """A fixed-base serial arm loaded from URDF, with a tool frame and task axes.

    Args:
        urdf: Path of the URDF file.
        tool_frame: The frame (link or joint name) whose position is the task. Default: the single
            leaf link of an unbranched chain.
        axes: The world axes of the tool position that form the task, e.g. ``"xz"`` or ``"xyz"``.
        orientation: ``"none"`` (a position task, the default), ``"full"``: three more task rows
            for the tool's orientation (a pose task; needs ``axes="xyz"`` and at least 6 joints),
            or ``"axis"``: two more rows that hold the tool's approach axis, its z axis, and leave
            the rotation about it free (needs ``axes="xyz"`` and at least 5 joints;
            :mod:`nnac.model.approach_axis`). A full pose's coordinates are the rotation vector log₃(R)
            of the tool's rotation R in world axes [rad], their Jacobian the angular rows of the
            ``LOCAL_WORLD_ALIGNED`` frame Jacobian (ω = J_ω q̇); differences of them are taken on
            SO(3) (:meth:`task_difference`), never as plain differences of rotation vectors.
        locked_joints: Joints to remove from the model, with their fixed positions [rad or m]. Movable
            joints off the path from the base to the tool frame that are not listed are locked at
            their neutral value (0, or the nearer limit where 0 is outside the range); see
            :attr:`auto_locked`.
        name: A name for messages and logs; the URDF's robot name by default.
        coulomb_smoothing: Joint speed below which Coulomb friction ramps through zero, f·tanh(q̇/ε)
            [rad/s]; it keeps the plant's friction smooth for the integrator.
        start_posture: The configuration runs start from when none is given [rad], shape (n,).
            Default: chosen from the URDF by :func:`nnac.model.posture.choose_start_posture` (inside the
            limits with a margin, far from singularity, light on the motors), on first use.

    Attributes:
        task_kinematics: What a task and its controller are given of the arm
            (:class:`~nnac.model.task_kinematics.TaskKinematics`: a massless copy of the model).
        ground_truth: The arm's dynamics (:class:`~nnac.model.ground_truth.GroundTruth`), for the
            plant, setup, the diagnostics and the model-based baselines.
        model: The arm's (reduced) Pinocchio model, with its inertias (the ground truth's).
        auto_locked: The off-chain joints this constructor locked itself, with their values.
        start_given: Whether the start posture was given (the catalog's, or the caller's) rather
            than chosen.
        joints_without_effort_limit: Joints whose URDF gives no (or a non-positive) effort limit:
            their torque is not clipped.
        joints_without_position_limits: Revolute or prismatic joints whose URDF gives no position
            range (lower = upper, the URDF default): they are treated as unbounded.

    Raises:
        UrdfError: for a missing or malformed file, a non-serial model or a floating base.
        FrameNotFoundError: for an unknown tool frame (the message lists the frames that exist).
        JointNotFoundError: for a locked joint that does not exist or is fixed.
        TaskAxesError: for unknown or repeated axes, more axes than joints, or a pose task with
            other axes than xyz.
        ConfigurationError: an unknown ``orientation``, or a pose task on fewer than 6 joints.
    """

    def __init__(
        self,
        urdf: str | Path,
        tool_frame: str | None = None,
        axes: str = "xyz",
        locked_joints: Mapping[str, float] | None = None,
        name: str | None = None,
        package_dirs: tuple[Path, ...] = (),
        coulomb_smoothing: float = 0.1,
        start_posture=None,
        orientation: str = "none",
    ):
        self.description: UrdfDescription = read_urdf(urdf)
        self.urdf_path = Path(urdf)
        self.package_dirs = tuple(Path(p) for p in package_dirs)
        self.name = name or self.description.name
        locked = {joint: finite_number(value, f"locked_joints[{shown(joint)}]")
                  for joint, value in dict(locked_joints or {}).items()}  # fmt: skip
        self.locked_joints = locked
        self.coulomb_smoothing = positive(coulomb_smoothing, "coulomb_smoothing", "rad/s")

        description = self.description
        self.tool_frame = tool_frame if tool_frame is not None else description.default_tool_frame()
        chain = description.chain_to(self.tool_frame)  # raises FrameNotFoundError
        movable = description.movable_joints
        for joint in locked:
            if joint not in description.joints:
                raise JointNotFoundError(joint, movable)
            if joint not in movable:
                raise JointNotFoundError(joint, movable, reason="cannot lock fixed joint")
        self.auto_locked = {
            j: neutral_value(description.joints[j])
            for j in movable
            if j not in chain and j not in locked
        }
        locked.update(self.auto_locked)

        self.model, self.data = build_model(description, locked)  # data: a user's scratch
        self.n = self.model.nv
        if self.model.nq != self.model.nv:
            raise UrdfError(
                "the model has joints with more coordinates than velocities, which nnac "
                "does not support",
                description.path,
            )
        if self.n == 0:
            raise UrdfError(
                f"no movable joint lies between {description.root_link!r} and {self.tool_frame!r}",
                description.path,
                self.tool_frame,
            )
        self.tool_frame_id = frame_id(self.model, self.tool_frame)
        self.joint_names: tuple[str, ...] = tuple(self.model.names[1:])

        self.orientation = check_orientation(orientation)
        self.axes = self._check_axes(axes)
        self.position_rows = len(self.axes)
        self.m = self.position_rows + ORIENTATIONS[self.orientation]

        joints = description.joints
        self.effort_limits = np.array([joints[j].effort for j in self.joint_names])  # [N·m]
        self.lower_limits = np.array([joints[j].lower for j in self.joint_names])  # [rad]
        self.upper_limits = np.array([joints[j].upper for j in self.joint_names])  # [rad]
        self.joints_without_effort_limit = tuple(
            j for j in self.joint_names if not joints[j].effort_given
        )
        self.joints_without_position_limits = tuple(
            j
            for j in self.joint_names
            if joints[j].type != "continuous" and not joints[j].limits_given
        )
        self._kinematics = TaskKinematics(
            self.model, description=description, locked_joints=locked,
            coulomb_smoothing=self.coulomb_smoothing, urdf_path=self.urdf_path, name=self.name,
            tool_frame=self.tool_frame,
            tool_frame_id=self.tool_frame_id, axes=self.axes, orientation=self.orientation,
            effort_limits=self.effort_limits, lower_limits=self.lower_limits,
            upper_limits=self.upper_limits,
        )  # fmt: skip
        self.ground_truth = GroundTruth(self.model, self._kinematics, self.coulomb_smoothing)
        self.damping = self.ground_truth.damping  # viscous [N·m·s/rad]
        self.coulomb_friction = self.ground_truth.coulomb_friction  # [N·m]
        self.start_given = start_posture is not None
        self._start_posture = (
            None
            if start_posture is None
            else self._kinematics.check_within_limits(start_posture, "start_posture")
        )
        self._start_report = None

    @property
    def start_posture(self) -> np.ndarray:
        """The configuration runs start from when none is given [rad], shape (n,) (a copy).

        The catalog's for a named arm; otherwise chosen from the URDF on first use (deterministic):
        see :func:`nnac.model.posture.choose_start_posture`.
        """
        if self._start_posture is None:
            self._start_posture = self.start_report().q
        kinematics = self._kinematics
        if self.orientation == "axis" and kinematics.axis_frame is None:
            kinematics.choosing = True  # the chart is being fixed from this posture's axis
            try:
                rotation = kinematics.tool_rotation(self._start_posture)
            finally:
                kinematics.choosing = False
            kinematics.axis_frame = approach_axis.chart(rotation[:, approach_axis.APPROACH])
        return self._start_posture.copy()

    @property
    def task_kinematics(self) -> TaskKinematics:
        """What a task and its controller are given of the arm: its kinematics, in a massless copy
        of the model (for an axis task, with its chart fixed from the start posture)."""
        kinematics = self._kinematics
        if self.orientation == "axis" and kinematics.axis_frame is None and not kinematics.choosing:
            _ = self.start_posture  # fixes the chart
        return kinematics

    def start_report(self):
        """The :class:`nnac.model.posture.StartPosture` figures of :attr:`start_posture` (σ_min, margins, gravity)."""
        if self._start_report is None:
            self._kinematics.choosing = True  # an axis task's chart follows the axis meanwhile
            try:
                if self._start_posture is None:
                    self._start_report = posture.choose_start_posture(self)
                else:
                    self._start_report = posture.describe_posture(self, self._start_posture)
            finally:
                self._kinematics.choosing = False
        return self._start_report

    # ------------------------------------------------------------------ construction

    @classmethod
    def load(
        cls,
        robot: str | Path,
        tool_frame: str | None = None,
        axes: str | None = None,
        locked_joints: Mapping[str, float] | None = None,
        orientation: str = "none",
    ) -> Robot:
        """Load a robot by catalog name (``planar3r``, ``panda``, ``ur5``, ``xarm7``) or URDF path.

        Arguments other than ``robot`` override the catalog's choices; for a path, ``axes``
        defaults to ``"xyz"``. ``orientation="full"`` makes the task a pose task (axes ``"xyz"``
        then by default).

        Raises:
            UnknownRobotError: for a name that is neither known nor an existing file.
            ConfigurationError: for a ``robot`` that is not text or a path, or holds a control
                character (:func:`nnac.checks.checked_path`).
        """
        checked_path(robot, "robot")  # a name or a path: neither holds a control character
        text = str(robot)
        if text in catalog.robot_names():
            spec = catalog.resolve(text)
            return cls(
                spec.urdf,
                tool_frame=spec.tool_frame if tool_frame is None else tool_frame,
                axes=(spec.axes if orientation == "none" else "xyz") if axes is None else axes,
                locked_joints=spec.locked_joints if locked_joints is None else locked_joints,
                name=spec.name,
                package_dirs=spec.package_dirs,
                # the catalog's start posture holds for the catalog's joints
                start_posture=spec.start
                if locked_joints is None or set(locked_joints) == set(spec.locked_joints)
                else None,
                orientation=orientation,
            )
        path = Path(text)
        if not path.suffix and not path.exists():
            catalog.resolve(text)  # raises UnknownRobotError listing the names
        axes = "xyz" if axes is None else axes
        return cls(path, tool_frame=tool_frame, axes=axes, locked_joints=locked_joints,
                   orientation=orientation)  # fmt: skip

    def _check_axes(self, axes: str) -> str:
        if not isinstance(axes, str) or not axes:
            raise TaskAxesError(str(axes), "give at least one axis")
        unknown = [a for a in axes if a not in _AXIS_ROWS]
        if unknown:
            raise TaskAxesError(axes, f"unknown axis {unknown[0]!r}")
        if len(set(axes)) != len(axes):
            raise TaskAxesError(axes, "an axis is repeated")
        if self.orientation != "none" and axes != "xyz":
            raise TaskAxesError(
                axes, "a pose task controls the whole position: give axes 'xyz' with it"
            )
        rows = 3 + ORIENTATIONS[self.orientation]
        if self.orientation != "none" and self.n < rows:
            what = "orientation" if self.orientation == "full" else "approach axis"
            raise ConfigurationError(
                "task",
                f"a pose task has {rows} rows (position and {what}) but only {self.n} joints lie "
                f"between the base and {self.tool_frame!r}: the task cannot be tracked",
            )
        if len(axes) > self.n:
            raise TaskAxesError(
                axes,
                f"{len(axes)} task axes but only {self.n} joints between the base and "
                f"{self.tool_frame!r}: the task cannot be tracked",
            )
        return axes

    def visual_meshes(self) -> dict[str, list[Path]]:
        """Each link's visual mesh files, resolved against the URDF's folder and ``package_dirs``.

        Raises:
            UrdfError: for a mesh that cannot be found (the message names where it looked).
        """
        return visual_meshes(self.description, self.package_dirs)

    def visual_geometry(self) -> pin.GeometryModel:
        """The URDF's visual geometry for this (reduced) model, meshes resolved to absolute paths.

        Raises:
            UrdfError: for a mesh that cannot be found, or geometry Pinocchio cannot read.
        """
        return build_visual_geometry(self.description, self.package_dirs, self.locked_joints)

    # ------------------------------------------------------------------ the two halves' questions

    # kinematics, what the task's controller may compute: asked of :attr:`task_kinematics`
    check_within_limits = _forward("task_kinematics", TaskKinematics, "check_within_limits")
    check_configuration = _forward("task_kinematics", TaskKinematics, "check_configuration")
    position = _forward("task_kinematics", TaskKinematics, "position")
    task_samples = _forward("task_kinematics", TaskKinematics, "task_samples")
    tool_rotation = _forward("task_kinematics", TaskKinematics, "tool_rotation")
    task_difference = _forward("task_kinematics", TaskKinematics, "task_difference")
    tool_position = _forward("task_kinematics", TaskKinematics, "tool_position")
    kinematics = _forward("task_kinematics", TaskKinematics, "kinematics")
    jacobian = _forward("task_kinematics", TaskKinematics, "jacobian")
    jacobian_time_derivative = _forward(
        "task_kinematics", TaskKinematics, "jacobian_time_derivative"
    )
    jacobian_derivatives = _forward("task_kinematics", TaskKinematics, "jacobian_derivatives")
    kinematics_and_derivatives = _forward(
        "task_kinematics", TaskKinematics, "kinematics_and_derivatives"
    )
    # dynamics, for the plant, setup and the diagnostics: asked of :attr:`ground_truth`
    mass_matrix = _forward("ground_truth", GroundTruth, "mass_matrix")
    coriolis_matrix = _forward("ground_truth", GroundTruth, "coriolis_matrix")
    gravity = _forward("ground_truth", GroundTruth, "gravity")
    friction = _forward("ground_truth", GroundTruth, "friction")
    bias_torque = _forward("ground_truth", GroundTruth, "bias_torque")
    forward_dynamics = _forward("ground_truth", GroundTruth, "forward_dynamics")
    cartesian_model = _forward("ground_truth", GroundTruth, "cartesian_model")
    operational_space_model = _forward("ground_truth", GroundTruth, "operational_space_model")

    @property
    def has_friction(self) -> bool:
        """True where the URDF gives non-zero damping or Coulomb friction."""
        return self.ground_truth.has_friction

    def __repr__(self) -> str:
        pose = f", orientation={self.orientation!r}" if self.orientation != "none" else ""
        return (
            f"Robot({self.name!r}, n={self.n}, tool_frame={self.tool_frame!r}, axes={self.axes!r}"
            f"{pose})"
        )
