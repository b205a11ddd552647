"""Baseline (a): Cartesian PD with no model, τ = Jᵀ(−K_p e − K_d ė)."""

from __future__ import annotations

import numpy as np

from nnac.checks import positive
from nnac.control.controllers._common import task_errors
from nnac.control.controllers.base import Controller, TaskSignals, checked_signals, signal_shapes

#: Rotational gains as a share of the translational ones where none are given (franka_ros's
#: Cartesian impedance example: 200 N/m against 20 N·m/rad).
ROTATION_SHARE = 0.1


class CartesianPD(Controller):
    """τ = Jᵀ(−K_p e − K_d ė): what a controller with no model at all does.

    Args:
        kp: Stiffness K_p [N/m]. Default 200 = K_v·Λ of the paper's gains, so the feedback matches the
            neural controller's −K_v s = −K_v ė − K_v Λ e.
        kd: Damping K_d [N·s/m]. Default 20 = the paper's K_v.
        kp_rotation, kd_rotation: K_p [N·m/rad] and K_d [N·m·s/rad] of a pose task's orientation
            rows. Default: :data:`ROTATION_SHARE` of ``kp`` and ``kd``.
    """

    def __init__(self, kp: float = 200.0, kd: float = 20.0, kp_rotation: float | None = None,
                 kd_rotation: float | None = None):  # fmt: skip
        self.kp = positive(kp, "kp", "N/m")
        self.kd = positive(kd, "kd", "N·s/m")
        self.kp_rotation = positive(
            ROTATION_SHARE * self.kp if kp_rotation is None else kp_rotation, "kp_rotation",
            "N·m/rad",
        )  # fmt: skip
        self.kd_rotation = positive(
            ROTATION_SHARE * self.kd if kd_rotation is None else kd_rotation, "kd_rotation",
            "N·m·s/rad",
        )  # fmt: skip

    def reset(self, task, period: float) -> None:
        """K_p, K_d on the position rows of ``task`` and the rotational ones on its orientation
        rows; the period is not used (no state)."""
        self.m = task.dimension
        self._shapes = signal_shapes(task.robot.n, self.m)
        self._diag = np.zeros(2 * self.m)
        rotation = np.arange(self.m) >= task.robot.position_rows
        self._kp = np.where(rotation, self.kp_rotation, self.kp)
        self._kd = np.where(rotation, self.kd_rotation, self.kd)

    def compute(self, signals: TaskSignals) -> np.ndarray:
        """τ = Jᵀ(−K_p e − K_d ė) [N·m], (n,)."""
        signals = checked_signals(signals, self._shapes)
        e, e_dot = task_errors(signals)
        self._diag[: self.m], self._diag[self.m :] = e, e_dot
        return signals.jacobian.T @ (-self._kp * e - self._kd * e_dot)

    def diagnostic_fields(self) -> dict[str, int | None]:
        return {"e": self.m, "e_dot": self.m}

    @property
    def diagnostic_vector(self) -> np.ndarray:
        return self._diag

    def feedback_damping(self) -> np.ndarray:
        """K_d on each row [N·s/m or N·m·s/rad], (m,)."""
        return self._kd.copy()

    def to_dict(self) -> dict:
        return {"kind": "cartesian_pd", "kp": self.kp, "kd": self.kd}
