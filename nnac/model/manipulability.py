"""Yoshikawa's manipulability of the task's position rows, w = √det(J_p J_pᵀ), along a run.

J_p (p, n) are the task's position rows of the tool's world-aligned Jacobian [m/rad], so w is in
m^p (per rad^p): the volume of the ellipsoid of tool velocities a unit joint velocity reaches, zero
where J_p loses rank. A diagnostic computed after a run from its logged q (the run's summary gives
its mean), and the value of :class:`~nnac.tasks.criteria.Manipulability` along a log.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def manipulability(kinematics, qs: np.ndarray) -> np.ndarray:
    """w = √det(J_p J_pᵀ) = σ₁⋯σ_p [m^p] at each posture, (N,), for postures ``qs`` (N, n) [rad].

    Args:
        kinematics: The arm's :class:`~nnac.model.task_kinematics.TaskKinematics` (its task's
            position rows; one pass of the frame Jacobian per posture, in a data of its own).
    """
    qs = np.asarray(qs, dtype=float).reshape(-1, kinematics.n)
    model, frame = kinematics.model, kinematics.tool_frame_id
    data = model.createData()
    rows = list(kinematics.position_indices)
    position = np.empty((qs.shape[0], len(rows), kinematics.n))
    for k, q in enumerate(qs):
        jacobian = pin.computeFrameJacobian(model, data, q, frame, _LWA)
        position[k] = jacobian.reshape(6, kinematics.n)[rows]
    # the product of J_p's singular values: as accurate near a singularity as the σ themselves,
    # where det(J_p J_pᵀ) would lose the digits of cond(J_p)²
    return np.prod(np.linalg.svd(position, compute_uv=False), axis=1)
