"""Baseline (b): Cartesian PD with exact gravity compensation, τ = Jᵀ(−K_p e − K_d ė) + g(q)."""

from __future__ import annotations

import numpy as np

from nnac.control.controllers._common import dynamics_of
from nnac.control.controllers.base import TaskSignals
from nnac.control.controllers.pd import CartesianPD
from nnac.model.ground_truth import GroundTruth
from nnac.model.robot import Robot


class PDGravity(CartesianPD):
    """τ = Jᵀ(−K_p e − K_d ė) + g(q), g from the arm's exact model (and its URDF friction).

    Args:
        dynamics: The arm's ground truth the controller is given, explicitly, by the code that
            sets it up (a model-based baseline: it assumes the user has identified the arm exactly);
            of a :class:`~nnac.model.robot.Robot`, its ``ground_truth``.
        kp, kd: As :class:`CartesianPD`.
        compensate_friction: Also add the URDF's joint friction at the measured q̇.
    """

    def __init__(
        self,
        dynamics: GroundTruth | Robot,
        kp: float = 200.0,
        kd: float = 20.0,
        compensate_friction: bool = True,
    ):
        super().__init__(kp, kd)
        self.dynamics = dynamics_of(dynamics)
        self.compensate_friction = compensate_friction

    def compute(self, signals: TaskSignals) -> np.ndarray:
        """τ = Jᵀ(−K_p e − K_d ė) + g(q) (+ the friction at q̇) [N·m], (n,)."""
        tau = super().compute(signals) + self.dynamics.gravity(signals.q)
        if self.compensate_friction and self.dynamics.has_friction:
            tau = tau + self.dynamics.friction(signals.qd)
        return tau

    def to_dict(self) -> dict:
        return {"kind": "pd_gravity", "kp": self.kp, "kd": self.kd}
