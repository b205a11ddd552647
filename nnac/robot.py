"""The robot layer: a serial URDF arm in Pinocchio, its task coordinates and its ground-truth dynamics.

:class:`Robot` answers two kinds of question and keeps them apart:

* **Kinematics** (what a real controller knows): the task coordinates x(q) of the tool frame along the
  selected world axes, the task Jacobian J(q), its time derivative J̇(q, q̇) and its partial
  derivatives ∂J/∂q_k. Jacobians are the rows of Pinocchio's ``LOCAL_WORLD_ALIGNED`` frame Jacobian:
  the tool's linear velocity in world axes.
* **Ground truth** (what only the simulated plant and the diagnostics may use): M(q), C(q, q̇)
  (Pinocchio's Coriolis matrix, so that Ṁ − 2C is skew), g(q), joint friction, forward dynamics (ABA),
  and the Cartesian model of the paper's eq. 4 or Khatib's operational-space model.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pinocchio as pin

from nnac import catalog
from nnac.exceptions import (
    ConfigurationError,
    JointNotFoundError,
    ShapeError,
    TaskAxesError,
    UrdfError,
)
from nnac.jacobian_derivatives import HessianLayout
from nnac.meshes import visual_meshes
from nnac.pinocchio_model import build_model, build_visual_geometry, frame_id, neutral_value
from nnac.urdf import UrdfDescription, read_urdf

_AXIS_ROWS = {"x": 0, "y": 1, "z": 2}
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class Robot:
    """A fixed-base serial arm loaded from URDF, with a tool frame and task axes.

    Args:
        urdf: Path of the URDF file.
        tool_frame: The frame (link or joint name) whose position is the task. Default: the single
            leaf link of an unbranched chain.
        axes: The world axes of the tool position that form the task, e.g. ``"xz"`` or ``"xyz"``.
        locked_joints: Joints to remove from the model, with their fixed positions [rad or m]. Movable
            joints off the path from the base to the tool frame that are not listed are locked at
            their neutral value (0, or the nearer limit where 0 is outside the range); see
            :attr:`auto_locked`.
        name: A name for messages and logs; the URDF's robot name by default.
        coulomb_smoothing: Joint speed below which Coulomb friction ramps through zero, f·tanh(q̇/ε)
            [rad/s]; it keeps the plant's friction smooth for the integrator.
        start_posture: The configuration runs start from when none is given [rad], shape (n,).
            Default: chosen from the URDF by :func:`nnac.posture.choose_start_posture` (inside the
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
        TaskAxesError: for unknown or repeated axes, or more axes than joints.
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

        self.axes = self._check_axes(axes)
        self.m = len(self.axes)
        self._rows = [_AXIS_ROWS[a] for a in self.axes]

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
        see :func:`nnac.posture.choose_start_posture`.
        """
        if self._start_posture is None:
            self._start_posture = self.start_report().q
        return self._start_posture.copy()

    def start_report(self):
        """The :class:`nnac.posture.StartPosture` figures of :attr:`start_posture` (σ_min, margins, gravity)."""
        from nnac import posture

        if self._start_report is None:
            if self._start_posture is None:
                self._start_report = posture.choose_start_posture(self)
            else:
                self._start_report = posture.describe_posture(self, self._start_posture)
        return self._start_report

    # ------------------------------------------------------------------ construction

    @classmethod
    def load(
        cls,
        robot: str | Path,
        tool_frame: str | None = None,
        axes: str | None = None,
        locked_joints: Mapping[str, float] | None = None,
    ) -> Robot:
        """Load a robot by catalog name (``planar3r``, ``panda``, ``ur5``, ``xarm7``) or URDF path.

        Arguments other than ``robot`` override the catalog's choices; for a path, ``axes``
        defaults to ``"xyz"``.

        Raises:
            UnknownRobotError: for a name that is neither known nor an existing file.
        """
        text = str(robot)
        if text in catalog.robot_names():
            spec = catalog.resolve(text)
            return cls(
                spec.urdf,
                tool_frame=spec.tool_frame if tool_frame is None else tool_frame,
                axes=spec.axes if axes is None else axes,
                locked_joints=spec.locked_joints if locked_joints is None else locked_joints,
                name=spec.name,
                package_dirs=spec.package_dirs,
                # the catalog's start posture holds for the catalog's joints
                start_posture=spec.start
                if locked_joints is None or set(locked_joints) == set(spec.locked_joints)
                else None,
            )
        path = Path(text)
        if not path.suffix and not path.exists():
            catalog.resolve(text)  # raises UnknownRobotError listing the names
        axes = "xyz" if axes is None else axes
        return cls(path, tool_frame=tool_frame, axes=axes, locked_joints=locked_joints)

    def _check_axes(self, axes: str) -> str:
        if not isinstance(axes, str) or not axes:
            raise TaskAxesError(str(axes), "give at least one axis")
        unknown = [a for a in axes if a not in _AXIS_ROWS]
        if unknown:
            raise TaskAxesError(axes, f"unknown axis {unknown[0]!r}")
        if len(set(axes)) != len(axes):
            raise TaskAxesError(axes, "an axis is repeated")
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
            ConfigurationError: a non-finite entry, or a joint outside its limits (named).
        """
        array = self.check_configuration(q, name)
        outside = np.flatnonzero((array < self.lower_limits) | (array > self.upper_limits))
        if outside.size:
            k = outside[0]
            raise ConfigurationError(
                name,
                f"joint {self.joint_names[k]!r} at {array[k]:.4g} is outside its limits "
                f"[{self.lower_limits[k]:.4g}, {self.upper_limits[k]:.4g}]",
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

    # ------------------------------------------------------------------ kinematics

    def position(self, q: np.ndarray) -> np.ndarray:
        """Task coordinates x(q): the tool frame's position along the task axes [m], shape (m,)."""
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[self.tool_frame_id].translation[self._rows]

    def tool_position(self, q: np.ndarray) -> np.ndarray:
        """The tool frame's full position in the base frame [m], shape (3,)."""
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[self.tool_frame_id].translation.copy()

    def kinematics(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """x(q) [m], shape (m,), and J(q) [m/rad], shape (m, n), in one pass (the control hot path)."""
        jacobian = pin.computeFrameJacobian(self.model, self.data, q, self.tool_frame_id, _LWA)
        # (6, n) even for n = 1, where Pinocchio hands back a vector
        jacobian = jacobian.reshape(6, self.n)
        return self.data.oMf[self.tool_frame_id].translation[self._rows], jacobian[self._rows]

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Task Jacobian J = ∂x/∂q [m/rad], shape (m, n)."""
        return self.kinematics(q)[1]

    def jacobian_time_derivative(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """J̇(q, q̇) = Σ_k ∂J/∂q_k q̇_k [m/(rad·s)], shape (m, n)."""
        pin.computeJointJacobiansTimeVariation(self.model, self.data, q, qd)
        pin.updateFramePlacements(self.model, self.data)
        dj = pin.getFrameJacobianTimeVariation(self.model, self.data, self.tool_frame_id, _LWA)
        return dj.reshape(6, self.n)[self._rows]

    def jacobian_derivatives(self, q: np.ndarray) -> np.ndarray:
        """All partial derivatives ∂J/∂q_k [m/rad²], shape (n, m, n); entry k is ∂J/∂q_k.

        Exact, in one pass of the kinematics (:mod:`nnac.jacobian_derivatives`).
        """
        if self._hessians is None:
            self._hessians = HessianLayout(self.model, self.model.createData(), self.tool_frame_id)
        return self._hessians.derivatives(q)[:, self._rows, :]

    # ------------------------------------------------------------------ ground truth

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia M(q) [kg·m²], shape (n, n), symmetric positive definite."""
        upper = pin.crba(self.model, self.data, q).reshape(self.n, self.n)
        return np.triu(upper) + np.triu(upper, 1).T

    def coriolis_matrix(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Coriolis matrix C(q, q̇) [N·m·s/rad], shape (n, n), with Ṁ − 2C skew-symmetric."""
        return (
            pin.computeCoriolisMatrix(self.model, self.data, q, qd).reshape(self.n, self.n).copy()
        )

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Gravity torque g(q) [N·m], shape (n,)."""
        return pin.computeGeneralizedGravity(self.model, self._gravity_data, q).copy()

    def friction(self, qd: np.ndarray) -> np.ndarray:
        """Joint friction torque from the URDF's ``<dynamics>`` [N·m], shape (n,).

        Viscous damping d·q̇ plus Coulomb friction f·tanh(q̇/ε); it opposes the motion, so the
        plant sees τ − friction.
        """
        return self.damping * qd + self.coulomb_friction * np.tanh(qd / self.coulomb_smoothing)

    def bias_torque(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """H(q, q̇) = g(q) + friction(q̇) [N·m], shape (n,): the paper's gravity-and-friction term."""
        return self.gravity(q) + self.friction(qd)

    def forward_dynamics(
        self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray, data: pin.Data | None = None
    ) -> np.ndarray:
        """Joint acceleration q̈ [rad/s²] from M q̈ + C q̇ + H = τ (ABA), shape (n,).

        Args:
            data: Pinocchio data to work in; a plant passes its own so that the controller's
                kinematics and the plant never share state.
        """
        work = self.data if data is None else data
        if self.has_friction:
            tau = tau - self.friction(qd)
        return pin.aba(self.model, work, q, qd, tau)

    @property
    def has_friction(self) -> bool:
        """True where the URDF gives non-zero damping or Coulomb friction."""
        return bool(np.any(self.damping) or np.any(self.coulomb_friction))

    def cartesian_model(self, q: np.ndarray, qd: np.ndarray):
        """The paper's Cartesian model M*, C*, H* (eq. 4); needs a square, regular J.

        See :func:`nnac.task_models.cartesian_model`.
        """
        from nnac.task_models import cartesian_model

        return cartesian_model(self, q, qd)

    def operational_space_model(self, q: np.ndarray, qd: np.ndarray):
        """Khatib's operational-space model Λ, μ, p of the task (any J of full row rank).

        See :func:`nnac.task_models.operational_space_model`.
        """
        from nnac.task_models import operational_space_model

        return operational_space_model(self, q, qd)

    def __repr__(self) -> str:
        return (
            f"Robot({self.name!r}, n={self.n}, tool_frame={self.tool_frame!r}, axes={self.axes!r})"
        )
