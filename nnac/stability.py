"""Will a digital loop at this period hold these gains on this arm? A ground-truth diagnostic.

A controller that feeds back −D_x ẋ in task space applies D = J_eᵀ D_x J_e in joint space (a
joint-space controller gives D directly). Held over a control period dt, the fastest mode of
q̈ = −M⁻¹ D q̇ decays as (1 − λ dt) per step, so the loop is unstable once λ·dt > 2, whatever the
plant's integrator. λ, the largest eigenvalue of M⁻¹D at the start, is the figure that says so. This uses the true M: it is a check made
for the user before the run, never an input to the controller.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nnac.robot import Robot

#: λ·dt above which the loop is certainly unstable.
UNSTABLE = 2.0
#: λ·dt above which the loop is close enough to the limit to warn.
MARGINAL = 1.0


@dataclass(frozen=True)
class LoopStiffness:
    """The loop's fastest damping rate against the control period.

    Attributes:
        rate: λ, the largest eigenvalue of M⁻¹ J_eᵀ D_x J_e [1/s].
        period: The control period dt [s].
        row_rates: The rate each task row would give alone (same eigenvalue with one row), (m,);
            None for a controller whose damping acts in joint space.
    """

    rate: float
    period: float
    row_rates: np.ndarray | None = None

    @property
    def product(self) -> float:
        """λ·dt: above 2 the digital loop cannot be stable."""
        return self.rate * self.period

    def describe(self) -> str:
        """One sentence with the figure (and, for task-space damping, the stiffest row)."""
        text = (
            f"the loop's fastest damping rate is λ = {self.rate:.3g} 1/s (largest eigenvalue of "
            f"M⁻¹D with D the joint-space velocity feedback), λ·dt = {self.product:.4g} against a "
            f"limit of {UNSTABLE:g} at dt = {self.period:g} s"
        )
        if self.row_rates is None:
            return text
        row = int(np.argmax(self.row_rates))
        return f"{text}; task row {row} alone gives {self.row_rates[row]:.3g} 1/s"

    def advice(self, strategy_rows: int) -> str:
        """What to change, given how many rows of X are tool rows."""
        period = f"or shorten the control period below {UNSTABLE / self.rate:.3g} s"
        if self.row_rates is None:
            return f"lower the velocity feedback gain, {period}"
        row = int(np.argmax(self.row_rates))
        if row >= strategy_rows:
            return f"lower K_v of the h rows (or the criterion's weight on light joints), {period}"
        return f"lower K_v, {period}"


def joint_loop_stiffness(
    robot: Robot, damping: np.ndarray, q: np.ndarray, period: float
) -> LoopStiffness:
    """The :class:`LoopStiffness` of a joint-space damping matrix ``damping`` (n, n) [N·m·s/rad] at q."""
    rate = np.linalg.eigvals(np.linalg.solve(robot.mass_matrix(q), damping)).real.max()
    return LoopStiffness(float(rate), period)


def loop_stiffness(
    robot: Robot, task_jacobian: np.ndarray, damping: np.ndarray, q: np.ndarray, period: float
) -> LoopStiffness:
    """The :class:`LoopStiffness` of task-space damping ``damping`` (m,) [N·s/m] at q."""
    mass = robot.mass_matrix(q)

    def rate(weights: np.ndarray) -> float:
        stiffness = task_jacobian.T @ (weights[:, None] * task_jacobian)
        return float(np.max(np.linalg.eigvals(np.linalg.solve(mass, stiffness)).real))

    rows = np.array(
        [rate(np.where(np.arange(damping.size) == i, damping, 0.0)) for i in range(damping.size)]
    )
    return LoopStiffness(rate(damping), period, rows)
