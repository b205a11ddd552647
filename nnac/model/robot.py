"""The robot layer: a serial URDF arm in Pinocchio, its task coordinates and its ground-truth dynamics.

:class:`Robot` answers two kinds of question and keeps them apart:

* **Kinematics** (what a real controller knows): the task coordinates x(q) of the tool frame along the
  selected world axes (and for a pose task its orientation as a rotation vector), the task Jacobian
  J(q), its time derivative J̇(q, q̇) and its partial derivatives ∂J/∂q_k. Jacobians are the rows of
  Pinocchio's ``LOCAL_WORLD_ALIGNED`` frame Jacobian: the tool's linear (and angular) velocity in
  world axes.
* **Ground truth** (what only the simulated plant and the diagnostics may use, from
  :class:`nnac.model.ground_truth.GroundTruth`): M(q), C(q, q̇) (Pinocchio's Coriolis matrix, so that
  Ṁ − 2C is skew), g(q), joint friction, forward dynamics (ABA), and the Cartesian model of the
  paper's eq. 4 or Khatib's operational-space model.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pinocchio as pin

from nnac.exceptions import (
    ConfigurationError,
    JointLimitError,
    JointNotFoundError,
    ShapeError,
    TaskAxesError,
    UrdfError,
)
from nnac.model import approach_axis, catalog, posture
from nnac.model.ground_truth import GroundTruth
from nnac.model.jacobian_derivatives import HessianLayout
from nnac.model.meshes import visual_meshes
from nnac.model.orientation import ORIENTATIONS, check_orientation
from nnac.model.pinocchio_model import build_model, build_visual_geometry, frame_id, neutral_value
from nnac.model.row_selection import RowSelection
from nnac.model.task_kinematics import TaskKinematics
from nnac.model.urdf import UrdfDescription, read_urdf

_AXIS_ROWS = {"x": 0, "y": 1, "z": 2}
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class Robot(TaskKinematics, GroundTruth):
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
        locked = dict(locked_joints or {})
        self.locked_joints = locked
        if not (coulomb_smoothing > 0):
            raise ConfigurationError(
                "coulomb_smoothing", f"must be > 0 rad/s, got {coulomb_smoothing}"
            )
        self.coulomb_smoothing = float(coulomb_smoothing)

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

        self.model, self.data = build_model(description, locked)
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
        full = self.orientation == "full"
        self._rows = [_AXIS_ROWS[a] for a in self.axes] + ([3, 4, 5] if full else [])
        self._task_rows_of = RowSelection(self._rows)  # of a frame Jacobian, (6, n)
        self._position_rows_of = self._task_rows_of.first(self.position_rows)  # of a position
        self._axis_frame: np.ndarray | None = None  # the approach axis's chart (axis tasks)
        self._choosing = False

        joints = description.joints
        self.effort_limits = np.array([joints[j].effort for j in self.joint_names])  # [N·m]
        self.lower_limits = np.array([joints[j].lower for j in self.joint_names])  # [rad]
        self.upper_limits = np.array([joints[j].upper for j in self.joint_names])  # [rad]
        self.damping = np.array(self.model.damping, dtype=float)  # viscous [N·m·s/rad]
        self.coulomb_friction = np.array(self.model.friction, dtype=float)  # [N·m]
        self.joints_without_effort_limit = tuple(
            j for j in self.joint_names if not joints[j].effort_given
        )
        self.joints_without_position_limits = tuple(
            j
            for j in self.joint_names
            if joints[j].type != "continuous" and not joints[j].limits_given
        )
        self._gravity_data = self.model.createData()
        self.start_given = start_posture is not None
        self._start_posture = (
            None
            if start_posture is None
            else self.check_within_limits(start_posture, "start_posture")
        )
        self._start_report = None
        self._hessians: HessianLayout | None = None

    @property
    def start_posture(self) -> np.ndarray:
        """The configuration runs start from when none is given [rad], shape (n,) (a copy).

        The catalog's for a named arm; otherwise chosen from the URDF on first use (deterministic):
        see :func:`nnac.model.posture.choose_start_posture`.
        """
        if self._start_posture is None:
            self._start_posture = self.start_report().q
        if self.orientation == "axis" and self._axis_frame is None:
            rotation = self.tool_rotation(self._start_posture)
            self._axis_frame = approach_axis.chart(rotation[:, approach_axis.APPROACH])
        return self._start_posture.copy()

    def start_report(self):
        """The :class:`nnac.model.posture.StartPosture` figures of :attr:`start_posture` (σ_min, margins, gravity)."""
        if self._start_report is None:
            self._choosing = True  # an axis task's chart follows the axis meanwhile
            try:
                if self._start_posture is None:
                    self._start_report = posture.choose_start_posture(self)
                else:
                    self._start_report = posture.describe_posture(self, self._start_posture)
            finally:
                self._choosing = False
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
        """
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

    # ------------------------------------------------------------------ input checks

    def check_within_limits(self, q: np.ndarray, name: str = "q0") -> np.ndarray:
        """:meth:`check_configuration`, and every joint inside its URDF position limits.

        Raises:
            ShapeError: wrong shape.
            ConfigurationError: a non-finite entry.
            JointLimitError: a joint outside its limits (the first one, named).
        """
        array = self.check_configuration(q, name)
        outside = np.flatnonzero((array < self.lower_limits) | (array > self.upper_limits))
        if outside.size:
            k = outside[0]
            raise JointLimitError(
                name, self.joint_names[k], array[k], self.lower_limits[k], self.upper_limits[k]
            )
        return array

    def check_configuration(self, q: np.ndarray, name: str = "q") -> np.ndarray:
        """Return ``q`` as a float array after checking its shape (n,) and finiteness.

        Raises:
            ShapeError: wrong shape.
            ConfigurationError: a non-finite entry.
        """
        array = np.asarray(q, dtype=float)
        if array.shape != (self.n,):
            raise ShapeError(name, (self.n,), array.shape)
        if not np.all(np.isfinite(array)):
            raise ConfigurationError(name, f"has a non-finite entry: {array}")
        return array

    def __repr__(self) -> str:
        pose = f", orientation={self.orientation!r}" if self.orientation != "none" else ""
        return (
            f"Robot({self.name!r}, n={self.n}, tool_frame={self.tool_frame!r}, axes={self.axes!r}"
            f"{pose})"
        )
