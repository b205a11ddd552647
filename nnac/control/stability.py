"""Will a digital loop at this period hold these gains on this arm? A ground-truth diagnostic.

A controller that feeds back −D_x ẋ in task space applies D = J_eᵀ D_x J_e in joint space (a
joint-space controller gives D directly). Held over a control period dt, the fastest mode of
q̈ = −M⁻¹ D q̇ decays as (1 − λ dt) per step, so the loop is unstable once λ·dt > 2, whatever the
plant's integrator. λ, the largest eigenvalue of M⁻¹D at the start, is the figure that says so; its
eigenvector says which joint moves in that mode (the light one, usually). This uses the true M: it
is a check made for the user before the run, never an input to the controller.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from nnac.control.controllers.base import Controller, JointDamped, TaskDamped
from nnac.exceptions import ConfigurationError, NnacWarning
from nnac.model.ground_truth import GroundTruth

if TYPE_CHECKING:
    from nnac.tasks.cartesian import Task

#: λ·dt above which the loop is certainly unstable.
UNSTABLE = 2.0
#: λ·dt above which the loop is close enough to the limit to warn.
MARGINAL = 1.0
#: λ·dt that advice aims for: well inside the limit, where the digital loop acts like the continuous one.
TARGET = 0.5


@dataclass(frozen=True)
class LoopStiffness:
    """The loop's fastest damping rate against the control period.

    Attributes:
        rate: λ, the largest eigenvalue of M⁻¹ J_eᵀ D_x J_e [1/s].
        period: The control period dt [s].
        joint: The joint that moves most in that fastest mode (by its share of the kinetic energy).
        row_rates: The rate each task row would give alone (same eigenvalue with one row), (m,);
            None for a controller whose damping acts in joint space.
    """

    rate: float
    period: float
    joint: str = ""
    row_rates: np.ndarray | None = None

    @property
    def product(self) -> float:
        """λ·dt: above 2 the digital loop cannot be stable."""
        return self.rate * self.period

    def describe(self) -> str:
        """One sentence with the figure and the joint that moves in the fastest mode."""
        text = (
            f"the loop's fastest damping rate is λ = {self.rate:.3g} 1/s (largest eigenvalue of "
            f"M⁻¹D with D the joint-space velocity feedback), λ·dt = {self.product:.4g} against a "
            f"limit of {UNSTABLE:g} at dt = {self.period:g} s"
        )
        return f"{text}; joint {self.joint!r} moves most in that mode" if self.joint else text

    def advice(self, tool_rows: int) -> str:
        """What to change, as options of ``nnac run``, given how many rows of X are tool rows.

        The period it suggests is always shorter than the current one: the one that brings λ·dt
        down to :data:`TARGET`.
        """
        period = f"or a control period of at most {TARGET / self.rate:.3g} s (--period)"
        if self.row_rates is None:
            return f"lower the velocity feedback gain, {period}"
        row = int(np.argmax(self.row_rates))
        if row >= tool_rows:
            return (
                f"the h rows are the stiffest: lower their K_v (--h-kv), or the criterion's weight "
                f"on joint {self.joint!r} (--weights), use derived gains (--gains auto), {period}"
            )
        return f"the tool rows are the stiffest: lower K_v (--kv), use --gains auto, {period}"


def _fastest_mode(dynamics, mass: np.ndarray, damping: np.ndarray) -> tuple[float, str]:
    """λ_max of M⁻¹D [1/s] and the joint with the largest kinetic-energy share in its mode."""
    values, vectors = np.linalg.eig(np.linalg.solve(mass, damping))
    k = int(np.argmax(values.real))
    mode = vectors[:, k].real
    share = mode * (mass @ mode)
    return float(values[k].real), dynamics.joint_names[int(np.argmax(np.abs(share)))]


def joint_loop_stiffness(
    dynamics: GroundTruth, damping: np.ndarray, q: np.ndarray, period: float
) -> LoopStiffness:
    """The :class:`LoopStiffness` of a joint-space damping matrix ``damping`` (n, n) [N·m·s/rad] at q.

    ``dynamics``: the arm's ground truth (or a :class:`~nnac.model.robot.Robot`), for M(q).
    """
    rate, joint = _fastest_mode(dynamics, dynamics.mass_matrix(q), damping)
    return LoopStiffness(rate, period, joint)


def loop_stiffness(
    dynamics: GroundTruth,
    task_jacobian: np.ndarray,
    damping: np.ndarray,
    q: np.ndarray,
    period: float,
) -> LoopStiffness:
    """The :class:`LoopStiffness` of task-space damping ``damping`` (m,) [N·s/m] at q.

    ``dynamics``: the arm's ground truth (or a :class:`~nnac.model.robot.Robot`), for M(q).
    """
    mass = dynamics.mass_matrix(q)

    def joint_damping(weights: np.ndarray) -> np.ndarray:
        return task_jacobian.T @ (weights[:, None] * task_jacobian)

    rows = np.array(
        [
            _fastest_mode(
                dynamics,
                mass,
                joint_damping(np.where(np.arange(damping.size) == i, damping, 0.0)),
            )[0]
            for i in range(damping.size)
        ]
    )
    rate, joint = _fastest_mode(dynamics, mass, joint_damping(damping))
    return LoopStiffness(rate, period, joint, rows)


def check_loop(task: Task, controller: Controller, q0: np.ndarray, period: float,
               dynamics: GroundTruth):  # fmt: skip
    """Refuse gains the digital loop cannot hold; warn near the limit. Returns the LoopStiffness.

    The controller must have been reset for this task and period; the task is only peeked at.
    ``dynamics`` gives the arm's M(q0) (:mod:`nnac.control.stability`).

    Raises:
        ConfigurationError: above λ·dt = 2, with the figure, the joint and what to change.
    """
    _, jacobian = task.peek(q0)
    if isinstance(controller, JointDamped):
        stiffness = joint_loop_stiffness(
            dynamics, controller.joint_damping(q0, jacobian), q0, period
        )
    elif isinstance(controller, TaskDamped):
        stiffness = loop_stiffness(dynamics, jacobian, controller.feedback_damping(), q0, period)
    else:
        return None
    if stiffness.product > UNSTABLE:
        raise ConfigurationError(
            "gains",
            f"too stiff for the control period: {stiffness.describe()}; "
            f"{stiffness.advice(task.tool_dimension)}",
        )
    if stiffness.product > MARGINAL:
        warnings.warn(
            f"gains close to what the control period can hold: {stiffness.describe()}; "
            f"{stiffness.advice(task.tool_dimension)}",
            NnacWarning,
            stacklevel=3,
        )
    return stiffness
