"""The paper's criterion: Ω = ½ qᵀq (eq. 24), the energy of joint displacement."""

from __future__ import annotations

import numpy as np

from nnac.tasks.criteria.base import RedundancyCriterion


class JointDisplacement(RedundancyCriterion):
    """Ω(q) = ½ qᵀq; ∇Ω = q, ∇²Ω = I. Its h = Nᵀq is the paper's eq. 28."""

    def value(self, q: np.ndarray) -> float:
        return 0.5 * float(q @ q)

    def values(self, qs: np.ndarray) -> np.ndarray:
        qs = np.asarray(qs, dtype=float)
        return 0.5 * np.einsum("ij,ij->i", qs, qs)

    def gradient(self, q: np.ndarray) -> np.ndarray:
        return np.array(q, dtype=float)

    def hessian(self, q: np.ndarray) -> np.ndarray:
        return np.eye(len(q))

    def to_dict(self) -> dict:
        return {"kind": "joint_displacement"}
