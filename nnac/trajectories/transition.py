"""A smooth move from a moving desired state to a setpoint: a quintic in time, then at rest."""

from __future__ import annotations

import numpy as np

from nnac.checks import positive
from nnac.trajectories.base import DesiredSamples, Trajectory, as_vector


class Transition(Trajectory):
    """From (p₀, v₀, a₀) at t = 0 to ``goal`` at rest at t = T along a quintic, then at ``goal``.

    Each coordinate follows the quintic polynomial that matches position, velocity and acceleration
    at both ends (zero velocity and acceleration at the goal), so replacing a running trajectory
    by a transition from its current desired state keeps x_d, ẋ_d and ẍ_d continuous.

    Args:
        start: p₀ [m], (m,).  goal: the setpoint [m], (m,).
        duration: T [s], > 0.
        start_velocity: v₀ [m/s], (m,); zero by default.
        start_acceleration: a₀ [m/s²], (m,); zero by default.
    """

    def __init__(self, start, goal, duration: float, start_velocity=None, start_acceleration=None):
        self.start = as_vector(start, "transition start")
        self.dimension = self.start.size
        self.goal = as_vector(goal, "transition goal", self.dimension)
        self.duration = positive(duration, "transition duration", "s")
        zero = np.zeros(self.dimension)
        self.start_velocity = as_vector(
            zero if start_velocity is None else start_velocity, "transition start_velocity",
            self.dimension,
        )  # fmt: skip
        self.start_acceleration = as_vector(
            zero if start_acceleration is None else start_acceleration,
            "transition start_acceleration", self.dimension,
        )  # fmt: skip
        self._coefficients = self._solve()

    def _solve(self) -> np.ndarray:
        """The six coefficients c₀..c₅ per coordinate, (6, m), of p(t) = Σ cₖ tᵏ."""
        T = self.duration
        p0, v0, a0 = self.start, self.start_velocity, self.start_acceleration
        # p(T) = goal, p'(T) = 0, p''(T) = 0 for the three highest coefficients
        end = np.array(
            [[T**3, T**4, T**5], [3 * T**2, 4 * T**3, 5 * T**4], [6 * T, 12 * T**2, 20 * T**3]]
        )
        rhs = np.vstack([
            self.goal - (p0 + v0 * T + 0.5 * a0 * T**2),
            -(v0 + a0 * T),
            -a0,
        ])  # fmt: skip
        high = np.linalg.solve(end, rhs)
        return np.vstack([p0, v0, 0.5 * a0, high])

    def sample(self, times: np.ndarray) -> DesiredSamples:
        """The quintic at ``times`` [s] (before 0: the start state; after T: the goal at rest)."""
        t = np.clip(np.asarray(times, dtype=float), 0.0, self.duration)[:, None]
        c = self._coefficients
        position = c[0] + t * (c[1] + t * (c[2] + t * (c[3] + t * (c[4] + t * c[5]))))
        velocity = c[1] + t * (2 * c[2] + t * (3 * c[3] + t * (4 * c[4] + t * 5 * c[5])))
        acceleration = 2 * c[2] + t * (6 * c[3] + t * (12 * c[4] + t * 20 * c[5]))
        after = t >= self.duration  # exactly at rest at the goal, not within round-off of it
        return DesiredSamples(
            np.where(after, self.goal, position),
            np.where(after, 0.0, velocity),
            np.where(after, 0.0, acceleration),
        )

    def to_dict(self) -> dict:
        return {
            "kind": "transition",
            "start": self.start.tolist(),
            "goal": self.goal.tolist(),
            "duration": self.duration,
            "start_velocity": self.start_velocity.tolist(),
            "start_acceleration": self.start_acceleration.tolist(),
        }
