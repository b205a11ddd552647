"""The arm's kinematics at one posture, as a pass of the task's kinematics left them.

A redundancy criterion that reads the arm (:class:`nnac.tasks.criteria.ArmCriterion`) is given an
:class:`ArmState` instead of q alone. Strategy 2's task builds it from the pass it already makes
for x, J and ∂J/∂q (:meth:`nnac.model.task_kinematics.TaskKinematics.state_after_pass`), so a
criterion costs no second pass of the kinematics; outside the task (checks, logs) the criterion
makes one of its own (:meth:`~nnac.model.task_kinematics.TaskKinematics.arm_state`).

Everything is in world axes (Pinocchio's ``LOCAL_WORLD_ALIGNED`` for frame Jacobians). The Pinocchio
data is valid until the next pass: a criterion reads it during its call and keeps nothing of it.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b along the LAST axis, broadcast (numpy's ``cross`` costs tens of µs in its axis
    handling at these sizes; this is a few)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def support_masks(model: pin.Model) -> np.ndarray:
    """M[i, k] true where joint k (velocity index) moves joint i's body, (njoints, n)."""
    masks = np.zeros((model.njoints, model.nv), dtype=bool)
    for joint in range(1, model.njoints):
        for support in model.supports[joint][1:]:
            masks[joint, model.joints[support].idx_v] = True
    return masks


def strict_ancestry(model: pin.Model) -> np.ndarray:
    """A[j, k] true where joint j (velocity index) strictly precedes joint k on k's chain, (n, n).

    Only one-degree-of-freedom joints are expected (nnac's arms: revolute and prismatic)."""
    n = model.nv
    ancestry = np.zeros((n, n), dtype=bool)
    for joint in range(1, model.njoints):
        k = model.joints[joint].idx_v
        for parent in model.supports[joint][1:-1]:  # the universe and the joint itself excluded
            ancestry[model.joints[parent].idx_v, k] = True
    return ancestry


class ArmState:
    """The arm at q: the task's x, J and ∂J/∂q, and Pinocchio's data of that pass.

    Attributes:
        q: Joint positions [rad or m], (n,).
        x: Task coordinates, (m,).  jacobian: J, (m, n).  derivatives: ∂J/∂q_k, (n, m, n).
        position_rows: How many leading rows of x and J are the tool's position [m, m/rad].
        model, data: The kinematic (massless) Pinocchio model and a data in which the joint
            placements ``data.oMi`` and the joint Jacobians ``data.J`` (world frame) are at q.
        ancestry: :func:`strict_ancestry` of the model, (n, n).
        supports: :func:`support_masks` of the model, (njoints, n).
        tool_frame_id: The tool frame's id in the model.
    """

    __slots__ = (
        "_angular",
        "_points",
        "ancestry",
        "data",
        "derivatives",
        "jacobian",
        "model",
        "position_rows",
        "q",
        "supports",
        "tool_frame_id",
        "x",
    )  # fmt: skip

    def __init__(self, q, x, jacobian, derivatives, position_rows, model, data, ancestry,
                 supports, tool_frame_id):  # fmt: skip
        self.q, self.x, self.jacobian, self.derivatives = q, x, jacobian, derivatives
        self.position_rows = position_rows
        self.model, self.data, self.ancestry = model, data, ancestry
        self.supports = supports
        self.tool_frame_id = tool_frame_id
        self._angular: np.ndarray | None = None
        self._points: dict = {}  # (joint, point) → its Jacobian: a criterion's calls share them

    @property
    def n(self) -> int:
        """The number of joints."""
        return self.q.size

    def joint_axes(self) -> np.ndarray:
        """ω_k, (3, n): column k is joint k's unit axis in world axes for a revolute joint, zero for
        a prismatic one (the angular rows of the joint Jacobians)."""
        if self._angular is None:
            self._angular = np.array(self.data.J[3:], dtype=float).reshape(3, self.n)
        return self._angular

    def frame_jacobian(self, frame_id: int | None = None) -> np.ndarray:
        """A frame's world-aligned Jacobian (6, n) (linear rows [m/rad], then angular), the tool's
        by default, from this pass's joint Jacobians (nothing is recomputed)."""
        frame = self.tool_frame_id if frame_id is None else frame_id
        pin.updateFramePlacement(self.model, self.data, frame)
        jacobian = pin.getFrameJacobian(self.model, self.data, frame, _LWA)
        return np.asarray(jacobian).reshape(6, self.n)

    def point_jacobian(self, joint_id: int, point: np.ndarray) -> np.ndarray:
        """∂p/∂q [m/rad], (3, n), of the point of joint ``joint_id``'s body that is at ``point``
        [m] (world) at q."""
        point = np.asarray(point, dtype=float)
        key = (joint_id, point.tobytes())
        known = self._points.get(key)
        if known is not None:
            return known.copy()
        linear = np.array(self.data.J[:3], dtype=float).reshape(3, self.n)
        # the world-frame joint Jacobian's linear rows are the velocity of the point at the world
        # origin: the body's point at p moves at v + ω × p
        jacobian = linear + cross(self.joint_axes().T, point).T
        jacobian[:, ~self.supports[joint_id]] = 0.0
        self._points[key] = jacobian
        return jacobian.copy()

    def point_jacobian_derivatives(self, joint_id: int, point: np.ndarray) -> np.ndarray:
        """∂/∂q_j of :meth:`point_jacobian`, (n, 3, n), entry j = ∂J_p/∂q_j [m/rad²], exact.

        For a serial chain: ∂J_k/∂q_j = ω_j × J_k where j precedes k (the whole distal part turns
        about joint j), ω_k × J_j where k precedes or is j (only the point moves), else 0."""
        jacobian = self.point_jacobian(joint_id, point)
        return point_derivatives(self.joint_axes(), jacobian, self.ancestry)


def point_derivatives(axes: np.ndarray, jacobian: np.ndarray, ancestry: np.ndarray) -> np.ndarray:
    """∂J/∂q_j for every j, (n, 3, n), of a point's Jacobian J (3, n) on a serial chain with joint
    axes ω (3, n) (zero columns for prismatic joints) and :func:`strict_ancestry` A (n, n)."""
    omega = axes.T  # (n, 3)
    columns = jacobian.T  # (n, 3)
    # first[j, k] = ω_j × J_k (j precedes k); second[j, k] = ω_k × J_j (otherwise)
    first = cross(omega[:, None, :], columns[None, :, :])
    second = cross(omega[None, :, :], columns[:, None, :])
    later = ancestry.T | np.eye(ancestry.shape[0], dtype=bool)  # k precedes or is j
    out = np.where(ancestry[:, :, None], first, np.where(later[:, :, None], second, 0.0))
    return np.ascontiguousarray(out.transpose(0, 2, 1))


def point_second_derivatives(axes: np.ndarray, jacobian: np.ndarray, ancestry: np.ndarray,
                             first: np.ndarray | None = None) -> np.ndarray:  # fmt: skip
    """∂²J/∂q_i∂q_j for every i, j, (n, n, 3, n) [m/rad³], of a point's Jacobian J (3, n) on a
    serial chain with joint axes ω (3, n) and :func:`strict_ancestry` A (n, n); ``first``: its
    :func:`point_derivatives` (n, 3, n) if already computed. Symmetric in i, j.

    The derivative along q_i of :func:`point_derivatives`' rule, with ∂ω_j/∂q_i = ω_i × ω_j where
    i precedes j (else 0, a joint's axis does not depend on the joints after it) and ∂J_k/∂q_i
    the first derivatives: where j precedes k, ∂_i(ω_j × J_k) = (∂_i ω_j) × J_k + ω_j × ∂_i J_k;
    where k precedes or is j, ∂_i(ω_k × J_j) = (∂_i ω_k) × J_j + ω_k × ∂_i J_j; else 0.
    A readable reference (numpy, a few hundred microseconds for n = 7), not a hot path."""
    n = ancestry.shape[0]
    first = point_derivatives(axes, jacobian, ancestry) if first is None else first
    omega, columns = axes.T, jacobian.T  # (n, 3)
    moved = first.transpose(0, 2, 1)  # [i, k] = ∂J_k/∂q_i, (n, n, 3)
    turned = np.where(ancestry[:, :, None], np.cross(omega[:, None, :], omega[None, :, :]), 0.0)
    # [i, j, k] for j preceding k, then for k preceding or being j
    distal = (np.cross(turned[:, :, None, :], columns[None, None, :, :])
              + np.cross(omega[None, :, None, :], moved[:, None, :, :]))  # fmt: skip
    proximal = (np.cross(turned[:, None, :, :], columns[None, :, None, :])
                + np.cross(omega[None, None, :, :], moved[:, :, None, :]))  # fmt: skip
    later = ancestry.T | np.eye(n, dtype=bool)  # [j, k]: k precedes or is j
    out = np.where(ancestry[None, :, :, None], distal,
                   np.where(later[None, :, :, None], proximal, 0.0))  # fmt: skip
    return np.ascontiguousarray(out.transpose(0, 1, 3, 2))
