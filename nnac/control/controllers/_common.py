"""Small pieces the task-space baselines share."""

from __future__ import annotations

import numpy as np

from nnac.control.controllers.base import TaskSignals
from nnac.exceptions import ConfigurationError


def task_errors(signals: TaskSignals) -> tuple[np.ndarray, np.ndarray]:
    """e = x − x_d [m] and ė = J q̇ − ẋ_d [m/s], each (m,)."""
    return signals.x - signals.xd, signals.jacobian @ signals.qd - signals.xd_dot


def check_same_arm(controller: str, robot, task) -> None:
    """Refuse a model-based controller given the model of another arm than the task's.

    Raises:
        ConfigurationError: if the joint counts differ.
    """
    if robot.n != task.robot.n:
        raise ConfigurationError(
            controller,
            f"was given the model of {robot.name} ({robot.n} joints) for a task on "
            f"{task.robot.name} ({task.robot.n} joints)",
        )
