"""A minimum-jerk rotation between two orientations, about one fixed axis (a slerp)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from nnac.checks import positive
from nnac.exceptions import ConfigurationError
from nnac.trajectories.base import DesiredSamples, as_vector, minimum_jerk
from nnac.trajectories.pose import OrientationProfile


class MinimumJerkSlerp(OrientationProfile):
    """R_d(t) = R₀ exp₃(s(τ) φ), φ = log₃(R₀ᵀR₁), τ = (t − delay)/T, s = 10τ³ − 15τ⁴ + 6τ⁵.

    The shortest rotation from R₀ to R₁ with a minimum-jerk time profile; before ``delay`` it rests
    at R₀, after ``delay + T`` at R₁. In world axes ω_d = R₀φ ṡ and ω̇_d = R₀φ s̈ (the axis R₀φ is
    fixed while R_d turns about it).

    Args:
        start, goal: Rotation vectors of R₀ and R₁ in world axes [rad], shape (3,) each.
        duration: T [s], > 0.  delay: [s], ≥ 0.

    Raises:
        ConfigurationError: a bad rotation vector, duration or delay, or R₁ a half turn from R₀
            (the shortest rotation between them is not unique).
    """

    def __init__(self, start, goal, duration: float, delay: float = 0.0):
        self.start = as_vector(start, "slerp start", 3)
        self.goal = as_vector(goal, "slerp goal", 3)
        self.duration = positive(duration, "slerp duration", "s")
        if not (np.isfinite(delay) and delay >= 0):
            raise ConfigurationError("slerp delay", f"must be >= 0 s, got {delay}")
        self.delay = float(delay)
        self._r0 = pin.exp3(self.start)
        self._phi = pin.log3(self._r0.T @ pin.exp3(self.goal))
        if np.linalg.norm(self._phi) > np.pi - 1e-6:
            raise ConfigurationError(
                "slerp goal",
                "is a half turn from the start: the shortest rotation is not unique; add a "
                "waypoint",
            )
        self._axis = self._r0 @ self._phi  # world axes

    def sample(self, times: np.ndarray) -> DesiredSamples:
        profile, rate, curvature = minimum_jerk(times, self.delay, self.duration)
        rotations = np.array([pin.log3(self._r0 @ pin.exp3(s * self._phi)) for s in profile])
        return DesiredSamples(
            rotations.reshape(-1, 3), rate[:, None] * self._axis, curvature[:, None] * self._axis
        )

    def to_dict(self) -> dict:
        return {
            "kind": "slerp",
            "start": self.start.tolist(),
            "goal": self.goal.tolist(),
            "duration": self.duration,
            "delay": self.delay,
        }
