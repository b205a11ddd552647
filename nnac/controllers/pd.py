"""Baseline (a): Cartesian PD with no model, τ = Jᵀ(−K_p e − K_d ė)."""

from __future__ import annotations

import numpy as np

from nnac.checks import positive
from nnac.controllers._common import task_errors
from nnac.controllers.base import Controller, TaskSignals, checked_signals, signal_shapes


class CartesianPD(Controller):
    """τ = Jᵀ(−K_p e − K_d ė): what a controller with no model at all does.

    Args:
        kp: Stiffness K_p [N/m]. Default 200 = K_v·Λ of the paper's gains, so the feedback matches the
            neural controller's −K_v s = −K_v ė − K_v Λ e.
        kd: Damping K_d [N·s/m]. Default 20 = the paper's K_v.
    """

    def __init__(self, kp: float = 200.0, kd: float = 20.0):
        self.kp = positive(kp, "kp", "N/m")
        self.kd = positive(kd, "kd", "N·s/m")

    def reset(self, task, period: float) -> None:
        """The same K_p, K_d on every row of ``task``; the period is not used (no state)."""
        self.m = task.dimension
        self._shapes = signal_shapes(task.robot.n, self.m)
        self._diag = np.zeros(2 * self.m)

    def compute(self, signals: TaskSignals) -> np.ndarray:
        """τ = Jᵀ(−K_p e − K_d ė) [N·m], (n,)."""
        signals = checked_signals(signals, self._shapes)
        e, e_dot = task_errors(signals)
        self._diag[: self.m], self._diag[self.m :] = e, e_dot
        return signals.jacobian.T @ (-self.kp * e - self.kd * e_dot)

    def diagnostic_fields(self) -> dict[str, int | None]:
        return {"e": self.m, "e_dot": self.m}

    @property
    def diagnostic_vector(self) -> np.ndarray:
        return self._diag

    def feedback_damping(self) -> np.ndarray:
        """K_d on every row [N·s/m], (m,)."""
        return np.full(self.m, self.kd)

    def to_dict(self) -> dict:
        return {"kind": "cartesian_pd", "kp": self.kp, "kd": self.kd}
