"""Baseline (c): operational-space control with the exact model (Khatib), plus a null-space posture."""

from __future__ import annotations

import numpy as np

from nnac.checks import positive
from nnac.control.controllers._common import check_same_arm, dynamics_of, task_errors
from nnac.control.controllers.base import Controller, TaskSignals, checked_signals, signal_shapes
from nnac.model.ground_truth import GroundTruth
from nnac.model.robot import Robot
from nnac.model.task_models import task_space_inertia


class OperationalSpaceController(Controller):
    """F = Λ(ẍ_d − k_d ė − k_p e) + μ + p, τ = JᵀF + (I − JᵀJ̄ᵀ)τ₀: the ideal model-based controller.

    Λ, μ, p are Khatib's operational-space inertia, Coriolis/centrifugal and gravity (+ friction)
    terms from the exact model, J̄ = M⁻¹JᵀΛ the dynamically consistent inverse, and
    τ₀ = M(−k₀ (q − q_rest) − d₀ q̇) a posture task acting in the null space only, written as an
    acceleration so that its rates are the same on light and heavy joints.

    Its gains are rates (per unit of the inertia Λ or M, so in 1/s² and 1/s), not forces; the PD
    baselines' ``kp``/``kd`` are forces (N/m, N·s/m), hence the different names.

    Args:
        dynamics: The arm's ground truth, the exact model the controller is given, handed over
            explicitly by the code that sets it up (of a :class:`~nnac.model.robot.Robot`, its
            ``ground_truth``).
        stiffness_rate: k_p [1/s²]. Default 100 (ω = 10 rad/s).
        damping_rate: k_d [1/s]. Default 20 (critically damped with k_p = 100).
        posture_stiffness_rate: k₀ [1/s²].  posture_damping_rate: d₀ [1/s].
        rest: q_rest [rad]; default the configuration at the first step.
    """

    def __init__(self, dynamics: GroundTruth | Robot, stiffness_rate: float = 100.0, damping_rate: float = 20.0,
                 posture_stiffness_rate: float = 10.0, posture_damping_rate: float = 6.0,
                 rest: np.ndarray | None = None):  # fmt: skip
        self.dynamics = dynamics_of(dynamics)
        self.stiffness_rate = positive(stiffness_rate, "stiffness_rate", "1/s²")
        self.damping_rate = positive(damping_rate, "damping_rate", "1/s")
        self.posture_stiffness_rate = positive(
            posture_stiffness_rate, "posture_stiffness_rate", "1/s²"
        )
        self.posture_damping_rate = positive(posture_damping_rate, "posture_damping_rate", "1/s")
        self.rest = None if rest is None else np.asarray(rest, dtype=float)

    def reset(self, task, period: float) -> None:
        """Forget q_rest (unless given); the period is not used (no state)."""
        check_same_arm("OperationalSpaceController", self.dynamics, task)
        self.m, self._rest = task.dimension, self.rest
        self._shapes = signal_shapes(task.robot.n, self.m)
        self._diag = np.zeros(2 * self.m)

    def compute(self, signals: TaskSignals) -> np.ndarray:
        """τ = JᵀF + (I − JᵀJ̄ᵀ)τ₀ [N·m], (n,)."""
        signals = checked_signals(signals, self._shapes)
        q, qd, jacobian = signals.q, signals.qd, signals.jacobian
        if self._rest is None:
            self._rest = q.copy()
        e, e_dot = task_errors(signals)
        self._diag[: self.m], self._diag[self.m :] = e, e_dot
        dynamics = self.dynamics
        mass = dynamics.mass_matrix(q)
        inertia, j_bar_t = task_space_inertia(mass, jacobian)
        bias = dynamics.coriolis_matrix(q, qd) @ qd + dynamics.bias_torque(q, qd)
        j_dot_qd = dynamics.jacobian_time_derivative(q, qd) @ qd
        # Λ(ẍ* − J̇q̇) + J̄ᵀ(Cq̇ + g + friction) = F, i.e. ẍ = ẍ* in closed loop
        command = signals.xd_ddot - self.damping_rate * e_dot - self.stiffness_rate * e
        force = inertia @ (command - j_dot_qd) + j_bar_t @ bias
        posture = mass @ (
            -self.posture_stiffness_rate * (q - self._rest) - self.posture_damping_rate * qd
        )
        null_projector = np.eye(q.size) - jacobian.T @ j_bar_t
        return jacobian.T @ force + null_projector @ posture

    def joint_damping(self, q: np.ndarray, jacobian: np.ndarray) -> np.ndarray:
        """k_d·JᵀΛJ + d₀·(I − JᵀJ̄ᵀ)M, what multiplies q̇ in τ [N·m·s/rad], (n, n)."""
        mass = self.dynamics.mass_matrix(q)
        inertia, j_bar_t = task_space_inertia(mass, jacobian)
        null_projector = np.eye(q.size) - jacobian.T @ j_bar_t
        return (
            self.damping_rate * jacobian.T @ inertia @ jacobian
            + self.posture_damping_rate * null_projector @ mass
        )

    def diagnostic_fields(self) -> dict[str, int | None]:
        return {"e": self.m, "e_dot": self.m}

    @property
    def diagnostic_vector(self) -> np.ndarray:
        return self._diag

    def to_dict(self) -> dict:
        return {"kind": "operational_space", "stiffness_rate": self.stiffness_rate,
                "damping_rate": self.damping_rate,
                "posture_stiffness_rate": self.posture_stiffness_rate,
                "posture_damping_rate": self.posture_damping_rate}  # fmt: skip
