"""Small pieces the task-space baselines share."""

from __future__ import annotations

import numpy as np

from nnac.control.controllers.base import TaskSignals
from nnac.exceptions import ConfigurationError
from nnac.model.ground_truth import GroundTruth
from nnac.model.robot import Robot


def dynamics_of(arm: GroundTruth | Robot) -> GroundTruth:
    """What a model-based baseline is handed: the arm's ground truth (a robot's own, if given one).

    The baselines are the only controllers that hold the arm's dynamics; setup or app code hands
    them over explicitly (the neural controller and the tasks get kinematics only).
    """
    return arm.ground_truth if isinstance(arm, Robot) else arm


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
