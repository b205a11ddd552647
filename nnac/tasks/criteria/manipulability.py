"""Yoshikawa's manipulability as a criterion: Ω = −log w, w = √det(J_p J_pᵀ) (the ``manipulability``
built-in).

w is the volume of the ellipsoid of tool velocities that a unit joint velocity reaches along the
task's position rows J_p, zero where J_p loses rank; minimising Ω = −log w keeps the arm away from
the singular postures of its position task. Ω is C^∞ wherever J_p has full row rank, and the task
refuses the postures where it has not (J itself is singular there).
"""

from __future__ import annotations

import numpy as np

from nnac.model.arm_state import ArmState, point_second_derivatives
from nnac.model.manipulability import manipulability
from nnac.model.task_kinematics import TaskKinematics
from nnac.tasks.criteria.arm_criterion import ArmCriterion
from nnac.tasks.criteria.manipulability_kernel import manipulability_terms


class Manipulability(ArmCriterion):
    """Ω(q) = −log w(q) = −½ log det(J_p J_pᵀ), with J_p (p, n) the task's position rows of J.

    With A = J_p J_pᵀ (p, p), J⁺ = J_pᵀA⁻¹ (n, p), R = J⁺J_p and J_k = ∂J_p/∂q_k:

        ∂Ω/∂q_k = −tr(J⁺ J_k),
        ∂²Ω/∂q_k∂q_l = −tr(J⁺ J_kl) − tr(J_k (I − R) J_lᵀ A⁻¹) + tr(J_k J⁺ J_l J⁺),

    exact: J_k and J_kl = ∂²J_p/∂q_k∂q_l from the serial chain's rule
    (:func:`~nnac.model.arm_state.point_derivatives`,
    :func:`~nnac.model.arm_state.point_second_derivatives`), in one compiled call a step
    (:mod:`nnac.tasks.criteria.manipulability_kernel`) that serves Ω, ∇Ω and ∇²Ω of a state.

    Units: w [m^p] (per rad^p), so Ω [-] is −log of w in metres, a change of unit shifts it by a
    constant; ∇Ω (n,) [1/rad, 1/m for a prismatic joint], ∇²Ω (n, n). Where J_p has lost rank
    (w = 0) Ω is +∞ and ∇Ω, ∇²Ω are NaN, which the augmented task reports as an error.

    Args:
        kinematics: The arm's :class:`~nnac.model.task_kinematics.TaskKinematics`
            (``robot.task_kinematics``): its position rows are J_p.
    """

    def __init__(self, kinematics: TaskKinematics):
        super().__init__(kinematics)
        self.rows = np.array(kinematics.position_indices, dtype=np.int64)
        self._last: tuple | None = None  # (state, Ω, ∇Ω, ∇²Ω) of the last state asked about

    def _terms(self, arm: ArmState) -> tuple:
        """Ω, ∇Ω and ∇²Ω at ``arm``, computed once per state (the task asks for all three)."""
        if self._last is None or self._last[0] is not arm:
            position = np.ascontiguousarray(arm.frame_jacobian()[:3])
            axes = np.ascontiguousarray(arm.joint_axes())
            _, value, gradient, hessian = manipulability_terms(position, axes, arm.ancestry,
                                                               self.rows)  # fmt: skip
            self._last = (arm, float(value), gradient, hessian)
        return self._last

    def value_at(self, arm: ArmState) -> float:
        return self._terms(arm)[1]

    def gradient_at(self, arm: ArmState) -> np.ndarray:
        return self._terms(arm)[2].copy()

    def hessian_at(self, arm: ArmState) -> np.ndarray:
        return self._terms(arm)[3].copy()

    def values(self, qs: np.ndarray) -> np.ndarray:
        """Ω at each row of ``qs`` (N, n) [rad], (N,), from one frame Jacobian a row and its
        singular values (:func:`nnac.model.manipulability.manipulability`), +∞ where w = 0. They
        keep their digits however near a singularity, where :meth:`value_at`'s Cholesky of
        J_pJ_pᵀ loses those of cond(J_p)² (a relative 1e-4 of w at the task's refusal threshold
        σ_min = 1e-6 σ_max): the two agree to rounding away from singular postures."""
        with np.errstate(divide="ignore"):
            return -np.log(manipulability(self.kinematics, qs))

    def reference_terms(self, arm: ArmState) -> tuple[float, np.ndarray, np.ndarray]:
        """Ω, ∇Ω and ∇²Ω at ``arm`` in plain numpy, the formulas above as written, with J_k from
        Pinocchio (``arm.derivatives``): the readable reference the compiled kernel is tested
        against (hundreds of microseconds; not for the control loop)."""
        p = arm.position_rows
        jacobian, first = arm.jacobian[:p], arm.derivatives[:, :p, :]  # (p, n), (n, p, n)
        gram = jacobian @ jacobian.T
        inverse = np.linalg.inv(gram)
        plus = jacobian.T @ inverse  # J⁺ (n, p)
        value = -0.5 * np.linalg.slogdet(gram)[1]
        gradient = -np.einsum("ab,kba->k", plus, first)
        position = arm.frame_jacobian()[:3]
        second = point_second_derivatives(arm.joint_axes(), position, arm.ancestry)
        second = second[:, :, self.rows, :]  # the task's rows, (n, n, p, n)
        projector = np.eye(self.n) - plus @ jacobian
        through = first @ plus  # J_k J⁺, (n, p, p)
        hessian = (
            -np.einsum("ba,klab->kl", plus, second)
            - np.einsum("kab,lab->kl", first @ projector, inverse @ first)
            + np.einsum("kab,lba->kl", through, through)
        )
        return float(value), gradient, hessian

    def to_dict(self) -> dict:
        return {"kind": "manipulability"}
