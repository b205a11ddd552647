"""Baseline (c): operational-space control with the exact model (Khatib), plus a null-space posture."""

from __future__ import annotations

import numpy as np

from nnac.controllers._common import positive_gain, task_errors
from nnac.controllers.base import Controller, TaskSignals
from nnac.robot import Robot


class OperationalSpaceController(Controller):
    """F = Λ(ẍ_d − K_d ė − K_p e) + μ + p, τ = JᵀF + (I − JᵀJ̄ᵀ)τ₀: the ideal model-based controller.

    Λ, μ, p are Khatib's operational-space inertia, Coriolis/centrifugal and gravity (+ friction)
    terms from the exact model, J̄ = M⁻¹JᵀΛ the dynamically consistent inverse, and
    τ₀ = M(−k_null (q − q_rest) − d_null q̇) a posture task acting in the null space only, written
    as an acceleration so that its rates are the same on light and heavy joints.

    Args:
        model: The arm whose exact model the controller is given.
        kp: Task stiffness as an acceleration gain [1/s²]. Default 100 (ω = 10 rad/s).
        kd: Task damping [1/s]. Default 20 (critically damped with kp = 100).
        k_null: Posture stiffness [1/s²].  d_null: posture damping [1/s].
        rest: q_rest [rad]; default the configuration at the first step.
    """

    def __init__(self, model: Robot, kp: float = 100.0, kd: float = 20.0, k_null: float = 10.0,
                 d_null: float = 6.0, rest: np.ndarray | None = None):  # fmt: skip
        self.model = model
        self.kp = positive_gain(kp, "kp", "1/s²")
        self.kd = positive_gain(kd, "kd", "1/s")
        self.k_null = positive_gain(k_null, "k_null", "1/s²")
        self.d_null = positive_gain(d_null, "d_null", "1/s")
        self.rest = None if rest is None else np.asarray(rest, dtype=float)

    def reset(self, n, m, period, row_gains=None) -> None:
        self.m, self._rest = m, self.rest
        self._diag = np.zeros(2 * m)

    def compute(self, signals: TaskSignals) -> np.ndarray:
        q, qd, jacobian = signals.q, signals.qd, signals.jacobian
        if self._rest is None:
            self._rest = q.copy()
        e, e_dot = task_errors(signals)
        self._diag[: self.m], self._diag[self.m :] = e, e_dot
        mass = self.model.mass_matrix(q)
        m_inv_jt = np.linalg.solve(mass, jacobian.T)
        inertia = np.linalg.inv(jacobian @ m_inv_jt)
        j_bar_t = inertia @ m_inv_jt.T
        bias = self.model.coriolis_matrix(q, qd) @ qd + self.model.bias_torque(q, qd)
        j_dot_qd = self.model.jacobian_time_derivative(q, qd) @ qd
        # Λ(ẍ* − J̇q̇) + J̄ᵀ(Cq̇ + g + friction) = F, i.e. ẍ = ẍ* in closed loop
        command = signals.xd_ddot - self.kd * e_dot - self.kp * e
        force = inertia @ (command - j_dot_qd) + j_bar_t @ bias
        posture = mass @ (-self.k_null * (q - self._rest) - self.d_null * qd)
        null_projector = np.eye(q.size) - jacobian.T @ j_bar_t
        return jacobian.T @ force + null_projector @ posture

    def joint_damping(self, q: np.ndarray, jacobian: np.ndarray) -> np.ndarray:
        """kd·JᵀΛJ + d_null·(I − JᵀJ̄ᵀ)M, what multiplies q̇ in τ [N·m·s/rad], (n, n)."""
        mass = self.model.mass_matrix(q)
        m_inv_jt = np.linalg.solve(mass, jacobian.T)
        inertia = np.linalg.inv(jacobian @ m_inv_jt)
        null_projector = np.eye(q.size) - jacobian.T @ inertia @ m_inv_jt.T
        return self.kd * jacobian.T @ inertia @ jacobian + self.d_null * null_projector @ mass

    def diagnostic_fields(self) -> dict[str, int | None]:
        return {"e": self.m, "e_dot": self.m}

    @property
    def diagnostic_vector(self) -> np.ndarray:
        return self._diag

    def to_dict(self) -> dict:
        return {"kind": "operational_space", "kp": self.kp, "kd": self.kd, "k_null": self.k_null,
                "d_null": self.d_null}  # fmt: skip
