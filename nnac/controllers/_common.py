"""Small pieces the task-space baselines share."""

from __future__ import annotations

import numpy as np

from nnac.controllers.base import TaskSignals
from nnac.trajectories.base import positive as positive_gain  # one check for every gain

__all__ = ["positive_gain", "task_errors"]


def task_errors(signals: TaskSignals) -> tuple[np.ndarray, np.ndarray]:
    """e = x − x_d [m] and ė = J q̇ − ẋ_d [m/s], each (m,)."""
    return signals.x - signals.xd, signals.jacobian @ signals.qd - signals.xd_dot
