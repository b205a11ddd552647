"""A pose task that leaves the rotation about the tool's approach axis free (``orientation="axis"``).

The task has 5 rows: the tool's position (3) and 2 rows that hold its approach axis a = R e_z (the
tool frame's z axis, world axes). Their coordinates are a chart of the unit sphere around a
reference axis a_ref (the approach axis at the robot's start posture), with an orthonormal frame
(u₁, u₂, a_ref):

    x_a = (u₁·a, u₂·a),   ẋ_a = ((a × u₁)·ω, (a × u₂)·ω),   ω = J_ω q̇,

so the rows' Jacobian is exact, (a × uᵢ)ᵀ J_ω, and errors are plain differences. The chart holds
while a stays within :data:`CHART_LIMIT` of a_ref (it folds at 90°); a desired axis beyond it is
refused. Before the start posture is known (while it is being chosen) the chart is centred on the
current axis.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from nnac.exceptions import TrajectoryError

#: The tool frame's axis that is the approach axis (z).
APPROACH = 2
#: The largest angle between an approach axis and the chart's reference axis [rad] (60°).
CHART_LIMIT = math.radians(60.0)


def chart(axis: np.ndarray) -> np.ndarray:
    """An orthonormal frame (u₁, u₂, axis) as columns, (3, 3), deterministic in ``axis`` (3,)."""
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    helper = np.eye(3)[int(np.argmin(np.abs(axis)))]  # the world axis least aligned with it
    first = np.cross(helper, axis)
    first /= np.linalg.norm(first)
    return np.column_stack([first, np.cross(axis, first), axis])


def coordinates(rotation: np.ndarray, frame: np.ndarray) -> np.ndarray:
    """x_a = (u₁·a, u₂·a) [-] for the tool rotation R (3, 3) in the chart ``frame`` (3, 3)."""
    return frame[:, :2].T @ rotation[:, APPROACH]


def _levers(rotation: np.ndarray, frame: np.ndarray) -> np.ndarray:
    """(a × u₁, a × u₂) as rows, (2, 3)."""
    return np.cross(rotation[:, APPROACH], frame[:, :2].T)


def jacobian_rows(rotation: np.ndarray, angular: np.ndarray, frame: np.ndarray) -> np.ndarray:
    """∂x_a/∂q = (a × uᵢ)ᵀ J_ω, (2, n), from J_ω (3, n) [rad/rad]."""
    return _levers(rotation, frame) @ angular


def derivative_rows(rotation, angular, angular_derivatives, frame) -> np.ndarray:
    """∂²x_a/∂q∂q_k for every k, (n, 2, n), from J_ω (3, n) and ∂J_ω/∂q_k (n, 3, n).

    The tool turns at J_ω e_k per unit q_k, so ∂a/∂q_k = (J_ω e_k) × a.
    """
    axis, levers = rotation[:, APPROACH], _levers(rotation, frame)
    out = np.einsum("ij,kjn->kin", levers, angular_derivatives)
    for k in range(angular.shape[1]):
        turned = np.cross(np.cross(angular[:, k], axis), frame[:, :2].T)  # (∂a/∂q_k) × uᵢ
        out[k] += turned @ angular
    return out


def time_derivative_rows(rotation, angular, angular_dot, qd, frame) -> np.ndarray:
    """d/dt of (a × uᵢ)ᵀ J_ω, (2, n), from J_ω, J̇_ω (3, n) and q̇ (n,)."""
    axis = rotation[:, APPROACH]
    turned = np.cross(np.cross(angular @ qd, axis), frame[:, :2].T)
    return turned @ angular + _levers(rotation, frame) @ angular_dot


def desired(frame: np.ndarray, samples) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A pose trajectory's orientation samples (rotation vectors r_d, ω_d, ω̇_d, each (N, 3)) as
    the axis rows' x_d, ẋ_d, ẍ_d, each (N, 2), exactly.

    Raises:
        TrajectoryError: at the first desired axis beyond :data:`CHART_LIMIT` from the chart's.
    """
    rotations, omega, omega_dot = samples
    axes = np.array([pin.exp3(r)[:, APPROACH] for r in rotations]).reshape(-1, 3)
    angles = np.arccos(np.clip(axes @ frame[:, 2], -1.0, 1.0))
    beyond = np.flatnonzero(angles > CHART_LIMIT)
    if beyond.size:
        raise TrajectoryError(
            f"the desired approach axis turns {math.degrees(angles[beyond[0]]):.0f}° from the "
            f"start posture's, beyond the {math.degrees(CHART_LIMIT):.0f}° an axis task covers: "
            "use --task pose, or start nearer the goal"
        )
    units = frame[:, :2].T  # (2, 3)
    levers = np.cross(axes[:, None, :], units[None, :, :])  # (N, 2, 3): a_d × uᵢ
    turning = np.cross(np.cross(omega, axes)[:, None, :], units[None, :, :])
    rate = np.einsum("kij,kj->ki", levers, omega)
    acceleration = np.einsum("kij,kj->ki", turning, omega) + np.einsum(
        "kij,kj->ki", levers, omega_dot
    )
    return axes @ units.T, rate, acceleration
