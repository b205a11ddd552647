"""A criterion that reads the arm: Ω from the kinematics at q, not from q alone.

Subclass :class:`ArmCriterion` and implement :meth:`ArmCriterion.value_at` and
:meth:`ArmCriterion.gradient_at`, which take an :class:`~nnac.model.arm_state.ArmState`: q, the task's
x (m,), J (m, n) and ∂J/∂q_k (n, m, n), the joint axes, any frame's Jacobian, any body point's
Jacobian and its derivatives, and the Pinocchio data of the pass (joint placements at q). Inside a
run the augmented task hands over the state of the pass it already made for x and J; outside a run
(checks, the log's Ω, tests) ``value(q)``, ``gradient(q)`` and ``hessian(q)`` make a pass of their
own, in a data of the criterion's, so both routes give the same numbers.

The contract, as for any criterion: Ω is a dimensionless scalar, ∇Ω has shape (n,) in 1/rad (1/m
for a prismatic joint), ∇²Ω (n, n); Ω must be twice continuously differentiable where the arm works,
because J_h = Nᵀ∇²Ω − … uses its Hessian (a kink in ∇Ω is a jump in the h rows' velocity).
:meth:`ArmCriterion.hessian_at` defaults to central differences of the gradient, each difference a
pass of the kinematics; the augmented task asks only for :meth:`ArmCriterion.hessian_along_at` the
null space, 2(n − m) passes a step, so a criterion that can give its Hessian exactly should.
"""

from __future__ import annotations

from abc import abstractmethod

import numpy as np

from nnac.model.arm_state import ArmState
from nnac.model.task_kinematics import TaskKinematics
from nnac.tasks.criteria.base import HESSIAN_STEP, RedundancyCriterion


class ArmCriterion(RedundancyCriterion):
    """A redundancy criterion computed from the arm's kinematics at q.

    Args:
        kinematics: The arm's :class:`~nnac.model.task_kinematics.TaskKinematics` (a
            :class:`~nnac.model.robot.Robot`'s ``task_kinematics``): the criterion's own passes use
            its model, in a data of their own.
    """

    reads_arm = True

    def __init__(self, kinematics: TaskKinematics):
        self.kinematics = kinematics
        self.n = kinematics.n
        self._data = kinematics.model.createData()
        self._difference_data = kinematics.model.createData()  # differences keep a state whole

    def state(self, q: np.ndarray, data=None) -> ArmState:
        """The arm's state at q [rad], (n,), from a pass of the criterion's own (in ``data``, a
        data of the kinematics' model, or the criterion's)."""
        data = self._data if data is None else data
        return self.kinematics.arm_state(np.asarray(q, dtype=float), data)

    @abstractmethod
    def value_at(self, arm: ArmState) -> float:
        """Ω [-] at the arm's state."""

    @abstractmethod
    def gradient_at(self, arm: ArmState) -> np.ndarray:
        """∇Ω at the arm's state, shape (n,)."""

    def hessian_at(self, arm: ArmState) -> np.ndarray:
        """∇²Ω at the arm's state, (n, n): central differences of :meth:`gradient_at` (2n passes of
        the kinematics) unless overridden."""
        hessian = self.hessian_along_at(arm, np.eye(self.n))
        return 0.5 * (hessian + hessian.T)

    def hessian_along_at(self, arm: ArmState, directions: np.ndarray) -> np.ndarray:
        """∇²Ω D for the columns of D (n, r), (n, r): the exact Hessian times D where the criterion
        has one (:attr:`exact_hessian`), else central differences of :meth:`gradient_at` along each
        column (2r passes of the kinematics)."""
        directions = np.asarray(directions, dtype=float)
        if self.exact_hessian:
            return np.asarray(self.hessian_at(arm), dtype=float) @ directions
        q = arm.q
        along = np.empty(directions.shape)
        for a in range(directions.shape[1]):
            step = HESSIAN_STEP * directions[:, a]
            scratch = self._difference_data
            plus = np.asarray(self.gradient_at(self.state(q + step, scratch)), dtype=float)
            minus = np.asarray(self.gradient_at(self.state(q - step, scratch)), dtype=float)
            along[:, a] = (plus - minus) / (2 * HESSIAN_STEP)
        return along

    @property
    def exact_hessian(self) -> bool:
        """Whether :meth:`hessian_at` is the criterion's own, not central differences."""
        return type(self).hessian_at is not ArmCriterion.hessian_at

    def value(self, q: np.ndarray) -> float:
        return float(self.value_at(self.state(q)))

    def gradient(self, q: np.ndarray) -> np.ndarray:
        return np.asarray(self.gradient_at(self.state(q)), dtype=float)

    def hessian(self, q: np.ndarray) -> np.ndarray:
        return np.asarray(self.hessian_at(self.state(q)), dtype=float)

    def hessian_along(self, q: np.ndarray, directions: np.ndarray) -> np.ndarray:
        return self.hessian_along_at(self.state(q), directions)
