"""A straight line with a minimum-jerk time profile."""

from __future__ import annotations

import numpy as np

from nnac.checks import positive
from nnac.exceptions import ConfigurationError
from nnac.trajectories.base import DesiredSamples, Trajectory, as_vector, minimum_jerk


class MinimumJerkLine(Trajectory):
    """From ``start`` to ``goal`` along a straight line in ``duration``, then at rest at ``goal``.

    x_d(t) = start + (goal − start) · s(τ), τ = t / T, s = 10τ³ − 15τ⁴ + 6τ⁵: zero velocity and
    acceleration at both ends (Flash and Hogan's minimum-jerk profile).

    Args:
        start, goal: End points [m], shape (m,) each.
        duration: T [s], > 0.
        delay: Time the target waits at ``start`` before moving [s], ≥ 0.
    """

    def __init__(self, start, goal, duration: float, delay: float = 0.0):
        self.start = as_vector(start, "line start")
        self.dimension = self.start.size
        self.goal = as_vector(goal, "line goal", self.dimension)
        self.duration = positive(duration, "line duration", "s")
        if not (np.isfinite(delay) and delay >= 0):
            raise ConfigurationError("line delay", f"must be >= 0 s, got {delay}")
        self.delay = float(delay)

    def sample(self, times: np.ndarray) -> DesiredSamples:
        profile, rate, curvature = (
            column[:, None] for column in minimum_jerk(times, self.delay, self.duration)
        )
        delta = self.goal - self.start
        return DesiredSamples(self.start + profile * delta, rate * delta, curvature * delta)

    def to_dict(self) -> dict:
        return {
            "kind": "line",
            "start": self.start.tolist(),
            "goal": self.goal.tolist(),
            "duration": self.duration,
            "delay": self.delay,
        }
