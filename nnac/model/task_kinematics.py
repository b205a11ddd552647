"""The task coordinates of the tool and their derivatives: what a real controller can compute.

:class:`TaskKinematics` is what a task and its controller are given of the arm: the task coordinates
x(q) (the tool frame's position along the task axes; for a pose task its orientation as a rotation
vector, or for an axis task its approach axis in a chart), the task Jacobian J(q), its time
derivative J̇(q, q̇) and every ∂J/∂q_k, with the joints' names and limits. Jacobians are rows of
Pinocchio's ``LOCAL_WORLD_ALIGNED`` frame Jacobian (world-axes linear and angular velocity), or for
an axis task built exactly from them (:mod:`nnac.model.approach_axis`).

It works on a copy of the arm's Pinocchio model with every inertia, armature, damping and friction
set to zero (:func:`kinematic_model`), in Pinocchio data of its own: kinematics do not read those
fields, so the figures are the same bits, and the controller's side of the code cannot compute
M(q), C or g even by accident (it gets zeros). The dynamics live in
:class:`nnac.model.ground_truth.GroundTruth`, which the plant owns.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from nnac.checks import real_floats
from nnac.exceptions import ConfigurationError, JointLimitError, ShapeError
from nnac.model import approach_axis
from nnac.model.arm_state import ArmState, strict_ancestry, support_masks
from nnac.model.jacobian_derivatives import HessianLayout
from nnac.model.orientation import ORIENTATIONS, rotation_difference
from nnac.model.row_selection import RowSelection
from nnac.model.urdf import UrdfDescription
from nnac.trajectories import DesiredSamples

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_AXIS_ROWS = {"x": 0, "y": 1, "z": 2}


def kinematic_model(model: pin.Model) -> pin.Model:
    """A copy of ``model`` with no mass: every inertia, armature, damping and friction zero.

    Its kinematics (placements, Jacobians, their derivatives) are the model's, bit for bit; its
    dynamics are zero, so that a controller given it cannot use the arm's model.
    """
    copy = model.copy()
    for joint in range(copy.njoints):
        copy.inertias[joint] = pin.Inertia.Zero()
    for name in ("armature", "damping", "friction", "rotorInertia"):
        setattr(copy, name, np.zeros(copy.nv))
    return copy


class TaskKinematics:
    """The kinematics of a task on an arm: what its controller is given of the arm.

    Built by :class:`nnac.model.robot.Robot` (its :attr:`~nnac.model.robot.Robot.task_kinematics`);
    the arguments are the robot's checked choices.

    Args:
        model: The arm's (reduced) Pinocchio model; a massless copy of it is kept.
        description: The URDF it was built from, and ``locked_joints`` (every locked joint, with its
            value [rad or m]) and ``coulomb_smoothing`` [rad/s]: the recipe
            :meth:`nnac.model.ground_truth.GroundTruth.of` rebuilds the arm's dynamics from, for a
            simulation or a check given only a task (no model of it is kept here).
        urdf_path, name, tool_frame, tool_frame_id, axes, orientation: As the robot's.
        effort_limits, lower_limits, upper_limits: Per joint [N·m, rad], (n,) each.

    Attributes:
        n: Joints.  m: task rows.  position_rows: the task's position rows (the first ones).
        position_indices: The rows of the tool's position (0, 1, 2 for x, y, z) that they are,
            in order, (position_rows,).
        joint_names: The joints' names, (n,).
    """

    def __init__(self, model: pin.Model, *, description: UrdfDescription, locked_joints: dict,
                 coulomb_smoothing: float, urdf_path: Path, name: str, tool_frame: str,
                 tool_frame_id: int,
                 axes: str, orientation: str, effort_limits: np.ndarray,
                 lower_limits: np.ndarray, upper_limits: np.ndarray):  # fmt: skip
        self.model = kinematic_model(model)
        self.data = self.model.createData()
        self.description, self.locked_joints = description, dict(locked_joints)
        self.coulomb_smoothing = coulomb_smoothing
        self.urdf_path = urdf_path
        self.name, self.tool_frame, self.tool_frame_id = name, tool_frame, tool_frame_id
        self.n = self.model.nv
        self.joint_names: tuple[str, ...] = tuple(self.model.names[1:])
        self.axes, self.orientation = axes, orientation
        self.position_rows = len(axes)
        self.m = self.position_rows + ORIENTATIONS[orientation]
        full = orientation == "full"
        self._rows = [_AXIS_ROWS[a] for a in axes] + ([3, 4, 5] if full else [])
        self._task_rows_of = RowSelection(self._rows)  # of a frame Jacobian, (6, n)
        self._position_rows_of = self._task_rows_of.first(self.position_rows)  # of a position
        self.position_indices: tuple[int, ...] = self._position_rows_of.rows
        self.effort_limits = effort_limits
        self.lower_limits, self.upper_limits = lower_limits, upper_limits
        #: The axis task's chart (the robot fixes it from its start posture), and whether the start
        #: posture is being chosen (the chart then follows the current axis).
        self.axis_frame: np.ndarray | None = None
        self.choosing = False
        self._hessians: HessianLayout | None = None
        self._ancestry: np.ndarray | None = None
        self._supports: np.ndarray | None = None

    def position(self, q: np.ndarray) -> np.ndarray:
        """Task coordinates x(q), shape (m,): the tool frame's position along the task axes [m],
        then for a pose task the rotation vector log₃(R) of its orientation [rad]."""
        pin.framesForwardKinematics(self.model, self.data, q)
        return self._coordinates(self.data.oMf[self.tool_frame_id])

    def _coordinates(self, placement: pin.SE3) -> np.ndarray:
        position = self._position_rows_of.take(placement.translation)
        if self.orientation == "none":
            return position
        if self.orientation == "axis":
            turn = approach_axis.coordinates(placement.rotation, self._chart(placement.rotation))
            return np.concatenate([position, turn])
        return np.concatenate([position, pin.log3(placement.rotation)])

    def _chart(self, rotation: np.ndarray) -> np.ndarray:
        """The axis task's chart: the start posture's, or the current axis's while choosing it."""
        if self.axis_frame is None:
            if self.choosing:
                return approach_axis.chart(rotation[:, approach_axis.APPROACH])
            raise ConfigurationError(
                "orientation", "an axis task's chart is fixed by the robot's start posture: "
                "take the kinematics from Robot.task_kinematics",
            )  # fmt: skip
        return self.axis_frame

    def task_samples(self, samples: DesiredSamples) -> DesiredSamples:
        """A trajectory's samples as task coordinates: an axis task's orientation columns (r_d,
        ω_d, ω̇_d, each (N, 3)) become its axis rows (N, 2); other tasks' are unchanged.

        Raises:
            TrajectoryError: a desired approach axis outside the axis task's chart.
        """
        if self.orientation != "axis":
            return samples
        frame = self._chart(np.eye(3))
        turn = approach_axis.desired(frame, tuple(array[:, 3:] for array in samples))
        return DesiredSamples(
            *(np.hstack([a[:, :3], b]) for a, b in zip(samples, turn, strict=True))
        )

    def tool_rotation(self, q: np.ndarray) -> np.ndarray:
        """The tool frame's rotation R in world axes, shape (3, 3)."""
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[self.tool_frame_id].rotation.copy()

    def task_difference(self, target: np.ndarray, x: np.ndarray) -> np.ndarray:
        """target − x for task coordinates, (m,) or (N, m): position rows subtracted [m]; orientation
        rows as the rotation vector log₃(R_target Rᵀ) [rad] that turns x's rotation into the
        target's (world axes), continuous however the two rotation vectors were written."""
        difference = np.array(target, dtype=float) - x
        if self.orientation != "full":  # positions, or the axis task's chart: plain differences
            return difference
        p = self.position_rows
        rows = difference.reshape(-1, self.m)
        targets, xs = np.reshape(target, (-1, self.m)), np.reshape(x, (-1, self.m))
        for k in range(rows.shape[0]):
            rows[k, p:] = rotation_difference(targets[k, p:], xs[k, p:])
        return rows.reshape(difference.shape)

    def tool_position(self, q: np.ndarray) -> np.ndarray:
        """The tool frame's full position in the base frame [m], shape (3,)."""
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[self.tool_frame_id].translation.copy()

    def kinematics(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """x(q) [m], shape (m,), and J(q) [m/rad], shape (m, n), in one pass (the control hot path)."""
        jacobian = pin.computeFrameJacobian(self.model, self.data, q, self.tool_frame_id, _LWA)
        # (6, n) even for n = 1, where Pinocchio hands back a vector
        return self._task_rows(self.data.oMf[self.tool_frame_id], jacobian.reshape(6, self.n))

    def _task_rows(self, placement: pin.SE3, jacobian: np.ndarray):
        """x and J from the tool frame's placement and its whole world-aligned Jacobian (6, n)."""
        if self.orientation == "none":
            position = self._position_rows_of.take(placement.translation)
            return position, self._task_rows_of.take(jacobian)
        if self.orientation == "axis":
            return self._coordinates(placement), self._axis_jacobian(placement.rotation, jacobian)
        return self._coordinates(placement), self._task_rows_of.take(jacobian)

    def _axis_jacobian(self, rotation: np.ndarray, jacobian: np.ndarray) -> np.ndarray:
        rows = approach_axis.jacobian_rows(rotation, jacobian[3:], self._chart(rotation))
        return np.vstack([jacobian[:3], rows])

    def _frame_state(self, data: pin.Data) -> tuple[np.ndarray, np.ndarray]:
        """R (3, 3) and the whole world-aligned frame Jacobian (6, n) from ``data``, whose joint
        Jacobians and frame placements a pass at q has already computed (nothing is recomputed)."""
        jacobian = pin.getFrameJacobian(self.model, data, self.tool_frame_id, _LWA)
        return data.oMf[self.tool_frame_id].rotation.copy(), jacobian.reshape(6, self.n)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Task Jacobian J = ∂x/∂q [m/rad], shape (m, n)."""
        return self.kinematics(q)[1]

    def jacobian_time_derivative(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """J̇(q, q̇) = Σ_k ∂J/∂q_k q̇_k [m/(rad·s)], shape (m, n)."""
        pin.computeJointJacobiansTimeVariation(self.model, self.data, q, qd)
        pin.updateFramePlacements(self.model, self.data)
        dj = pin.getFrameJacobianTimeVariation(self.model, self.data, self.tool_frame_id, _LWA)
        dj = dj.reshape(6, self.n)
        if self.orientation != "axis":
            return self._task_rows_of.take(dj)
        rotation, jacobian = self._frame_state(self.data)  # the pass above computed both
        rows = approach_axis.time_derivative_rows(rotation, jacobian[3:], dj[3:], qd,
                                                  self._chart(rotation))  # fmt: skip
        return np.vstack([dj[:3], rows])

    def jacobian_derivatives(self, q: np.ndarray) -> np.ndarray:
        """All partial derivatives ∂J/∂q_k [m/rad²], shape (n, m, n); entry k is ∂J/∂q_k.

        Exact, in one pass of the kinematics (:mod:`nnac.model.jacobian_derivatives`).
        """
        if self._hessians is None:
            self._hessians = HessianLayout(self.model, self.model.createData(), self.tool_frame_id)
        if self.orientation != "axis":
            return self._hessians.derivatives(q, self._task_rows_of)
        return self._task_derivatives(self._hessians.derivatives(q))

    def kinematics_and_derivatives(self, q: np.ndarray):
        """x(q) (m,), J(q) (m, n) and every ∂J/∂q_k (n, m, n), as :meth:`kinematics` and
        :meth:`jacobian_derivatives` give them, from the one pass of the kinematics the derivatives
        need (strategy 2's hot path)."""
        derivatives = self.jacobian_derivatives(q)
        if self._hessians.layout == "n-pass":  # its passes leave no Jacobian at q behind
            return (*self.kinematics(q), derivatives)
        data = self._hessians.data
        jacobian = pin.getFrameJacobian(self.model, data, self.tool_frame_id, _LWA)
        x, jacobian = self._task_rows(data.oMf[self.tool_frame_id], jacobian.reshape(6, self.n))
        return x, jacobian, derivatives

    def state_after_pass(self, q, x, jacobian, derivatives) -> ArmState:
        """The :class:`~nnac.model.arm_state.ArmState` of the pass :meth:`kinematics_and_derivatives`
        just made at q, with its x, J and ∂J/∂q: the joint placements and Jacobians it left are
        read, not recomputed (where the derivatives came from n passes, one pass of the joint
        Jacobians at q is made)."""
        data = self._hessians.data
        if self._hessians.layout == "n-pass":
            pin.computeJointJacobians(self.model, data, q)
        return ArmState(q, x, jacobian, derivatives, self.position_rows, self.model, data,
                        self.ancestry, self.supports, self.tool_frame_id)  # fmt: skip

    def arm_state(self, q: np.ndarray, data: pin.Data) -> ArmState:
        """The :class:`~nnac.model.arm_state.ArmState` at q from a pass of its own in ``data`` (a
        data of :attr:`model` that the caller owns; the task's own data is left as it is)."""
        q = np.asarray(q, dtype=float)
        if self._hessians is None:
            self._hessians = HessianLayout(self.model, self.model.createData(), self.tool_frame_id)
        hessians = self._hessians.on(data)
        frame = hessians.derivatives(q)  # (n, 6, n)
        if hessians.layout == "n-pass":  # its passes leave no Jacobian at q behind
            pin.computeJointJacobians(self.model, data, q)
            pin.updateFramePlacements(self.model, data)
        self._hessians.layout = hessians.layout
        placement = data.oMf[self.tool_frame_id]
        whole = pin.getFrameJacobian(self.model, data, self.tool_frame_id, _LWA).reshape(6, self.n)
        x, jacobian = self._task_rows(placement, whole)
        if self.orientation == "axis":
            rotation = placement.rotation.copy()
            rows = approach_axis.derivative_rows(rotation, whole[3:], frame[:, 3:, :],
                                                 self._chart(rotation))  # fmt: skip
            derivatives = np.concatenate([frame[:, :3, :], rows], axis=1)
        else:
            derivatives = np.ascontiguousarray(self._task_rows_of.take(frame, axis=1))
        return ArmState(q, x, jacobian, derivatives, self.position_rows, self.model, data,
                        self.ancestry, self.supports, self.tool_frame_id)  # fmt: skip

    @property
    def supports(self) -> np.ndarray:
        """:func:`~nnac.model.arm_state.support_masks` of the arm's joints, (njoints, n)."""
        if self._supports is None:
            self._supports = support_masks(self.model)
        return self._supports

    @property
    def ancestry(self) -> np.ndarray:
        """:func:`~nnac.model.arm_state.strict_ancestry` of the arm's joints, (n, n)."""
        if self._ancestry is None:
            self._ancestry = strict_ancestry(self.model)
        return self._ancestry

    def _task_derivatives(self, derivatives: np.ndarray) -> np.ndarray:
        """The axis task's rows of ∂J/∂q from the frame's (n, 6, n), from the Hessian's pass."""
        rotation, jacobian = self._frame_state(self._hessians.data)  # the Hessian's pass at q
        rows = approach_axis.derivative_rows(rotation, jacobian[3:], derivatives[:, 3:, :],
                                             self._chart(rotation))  # fmt: skip
        return np.concatenate([derivatives[:, :3, :], rows], axis=1)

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
        """Return ``q`` as a float64 array after checking that it holds real numbers (no string,
        bool, complex or object array is converted), its shape (n,) and its finiteness.

        Raises:
            ShapeError: wrong shape.
            ConfigurationError: not real numbers, or a non-finite entry; naming ``name``.
        """
        array = real_floats(q, name)
        if array.shape != (self.n,):
            raise ShapeError(name, (self.n,), array.shape)
        if not np.all(np.isfinite(array)):
            raise ConfigurationError(name, f"has a non-finite entry: {array}")
        return array

    def __repr__(self) -> str:
        return f"TaskKinematics({self.name!r}, n={self.n}, axes={self.axes!r})"
