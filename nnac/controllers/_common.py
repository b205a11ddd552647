"""Small pieces the task-space baselines share."""

from __future__ import annotations

import numpy as np

from nnac.controllers.base import TaskSignals
from nnac.exceptions import ConfigurationError


def positive_gain(value: float, name: str, unit: str) -> float:
    """``value`` as a float after checking that it is finite and > 0."""
    number = float(value)
    if not (np.isfinite(number) and number > 0):
        raise ConfigurationError(name, f"must be > 0 {unit}, got {value!r}")
    return number


def task_errors(signals: TaskSignals) -> tuple[np.ndarray, np.ndarray]:
    """e = x − x_d [m] and ė = J q̇ − ẋ_d [m/s], each (m,)."""
    return signals.x - signals.xd, signals.jacobian @ signals.qd - signals.xd_dot
