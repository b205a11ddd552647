"""The arm's ground-truth dynamics, for the simulated plant, offline tuning and diagnostics only.

:class:`GroundTruth` is the half of :class:`nnac.model.robot.Robot` that a real controller does not have:
M(q), C(q, q̇) (Pinocchio's Coriolis matrix, so that Ṁ − 2C is skew), g(q), the URDF's joint
friction, forward dynamics (ABA), and the task-space models built from them. The neural controller
never calls any of it.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from nnac.model.task_models import cartesian_model, operational_space_model


class GroundTruth:
    """Dynamics of the nominal URDF model. Mixed into :class:`nnac.model.robot.Robot`, which provides
    ``model``, ``data``, ``n``, ``damping``, ``coulomb_friction``, ``coulomb_smoothing`` and a
    spare ``_gravity_data``."""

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

        See :func:`nnac.model.task_models.cartesian_model`.
        """
        return cartesian_model(self, q, qd)

    def operational_space_model(self, q: np.ndarray, qd: np.ndarray):
        """Khatib's operational-space model Λ, μ, p of the task (any J of full row rank).

        See :func:`nnac.model.task_models.operational_space_model`.
        """
        return operational_space_model(self, q, qd)
