"""The arm's ground-truth dynamics, for the simulated plant, offline tuning and diagnostics only.

:class:`GroundTruth` is what a real controller does not have: M(q), C(q, q̇) (Pinocchio's Coriolis
matrix, so that Ṁ − 2C is skew), g(q), the URDF's joint friction, forward dynamics (ABA), and the
task-space models built from them. It is an object of its own, with its own Pinocchio data: the
plant owns one (:class:`nnac.sim.plant.Plant`), setup and diagnostics read the robot's
(:attr:`nnac.model.robot.Robot.ground_truth`), and the model-based baselines are handed one
explicitly. A task and the neural controller get :class:`nnac.model.task_kinematics.TaskKinematics`
only, which holds no reference to it.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from nnac.model.pinocchio_model import build_model
from nnac.model.task_kinematics import TaskKinematics
from nnac.model.task_models import cartesian_model, operational_space_model


class GroundTruth:
    """Dynamics of the nominal URDF model.

    Args:
        model: The arm's (reduced) Pinocchio model, with its inertias; it is not copied.
        task_kinematics: The task's kinematics (J and J̇ for the task-space models and the
            baselines; the reference goes this way only).
        coulomb_smoothing: Joint speed below which Coulomb friction ramps through zero [rad/s].

    Attributes:
        damping: Viscous friction per joint [N·m·s/rad], (n,).  coulomb_friction: [N·m], (n,).
        has_friction: True where the URDF gives non-zero damping or Coulomb friction.
    """

    def __init__(self, model: pin.Model, task_kinematics: TaskKinematics, coulomb_smoothing: float):
        self.model, self.data = model, model.createData()
        self._gravity_data = model.createData()
        self.task_kinematics = kinematics = task_kinematics
        self.n, self.name, self.joint_names = model.nv, kinematics.name, kinematics.joint_names
        self.tool_frame_id = kinematics.tool_frame_id
        self.lower_limits, self.upper_limits = kinematics.lower_limits, kinematics.upper_limits
        self.damping = np.array(model.damping, dtype=float)
        self.coulomb_friction = np.array(model.friction, dtype=float)
        self.coulomb_smoothing = float(coulomb_smoothing)
        self.has_friction = bool(np.any(self.damping) or np.any(self.coulomb_friction))

    @classmethod
    def of(cls, kinematics: TaskKinematics) -> GroundTruth:
        """The dynamics of the arm ``kinematics`` describes, rebuilt from its URDF (a new model).

        For a simulation or a check that is given a task alone: the task keeps the URDF, never a
        model of its dynamics.
        """
        model, _ = build_model(kinematics.description, kinematics.locked_joints)
        return cls(model, kinematics, kinematics.coulomb_smoothing)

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

    def forward_dynamics(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray,
                         data: pin.Data | None = None, model: pin.Model | None = None) -> np.ndarray:  # fmt: skip
        """Joint acceleration q̈ [rad/s²] from M q̈ + C q̇ + H = τ (ABA), shape (n,).

        Args:
            data: Pinocchio data to work in; the plant passes its own.
            model: A variant of this model to integrate (the plant's, with its armature raised or
                a payload), ``data`` created from it; this one by default.
        """
        if self.has_friction:
            tau = tau - self.friction(qd)
        return pin.aba(self.model if model is None else model,
                       self.data if data is None else data, q, qd, tau)  # fmt: skip

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """The task Jacobian J(q) [m/rad], (m, n) (:meth:`TaskKinematics.jacobian`)."""
        return self.task_kinematics.jacobian(q)

    def jacobian_time_derivative(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """J̇(q, q̇) [m/(rad·s)], (m, n) (:meth:`TaskKinematics.jacobian_time_derivative`)."""
        return self.task_kinematics.jacobian_time_derivative(q, qd)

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

    def __repr__(self) -> str:
        return f"GroundTruth({self.name!r}, n={self.n})"
