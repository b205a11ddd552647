"""Joint-limit avoidance: a convex barrier that is zero mid-range and grows without bound at a limit."""

from __future__ import annotations

import numpy as np

from nnac.exceptions import ConfigurationError
from nnac.tasks.criteria.base import RedundancyCriterion


class JointLimits(RedundancyCriterion):
    """Ω(q) = (1/n) Σᵢ [ (uᵢ − lᵢ)² / (4 (uᵢ − qᵢ)(qᵢ − lᵢ)) − 1 ] over joints with finite limits.

    Each term is 0 at the middle of the range, convex on (lᵢ, uᵢ), and → ∞ at either limit (the
    classic barrier of Zghal et al.). Outside the limits Ω is +∞ and the gradient is NaN, which the
    augmented task reports as an error. Joints with an infinite limit contribute nothing.

    Args:
        lower, upper: Joint limits [rad], shape (n,) each; build from a robot with
            :meth:`from_robot`.

    Raises:
        ConfigurationError: shapes that differ, or a lower limit not below its upper limit.
    """

    def __init__(self, lower, upper):
        self.lower = np.asarray(lower, dtype=float).ravel()
        self.upper = np.asarray(upper, dtype=float).ravel()
        if self.lower.shape != self.upper.shape:
            raise ConfigurationError(
                "JointLimits", f"lower {self.lower.shape} and upper {self.upper.shape} differ"
            )
        self.n = self.lower.size
        self.active = np.isfinite(self.lower) & np.isfinite(self.upper)
        if np.any(self.lower[self.active] >= self.upper[self.active]):
            raise ConfigurationError("JointLimits", "every lower limit must be below its upper one")
        lower = np.where(self.active, self.lower, 0.0)  # unbounded joints take no part
        upper = np.where(self.active, self.upper, 0.0)
        self._span2 = (upper - lower) ** 2 / 4.0
        self._sum = upper + lower

    @classmethod
    def from_robot(cls, robot) -> JointLimits:
        """The criterion for a :class:`nnac.Robot`'s URDF joint limits."""
        return cls(robot.lower_limits, robot.upper_limits)

    def _terms(self, q):
        upper_gap = np.where(self.active, self.upper - q, 1.0)
        lower_gap = np.where(self.active, q - self.lower, 1.0)
        return upper_gap * lower_gap, np.where(self.active, self._sum - 2 * q, 0.0)

    def value(self, q: np.ndarray) -> float:
        return float(self.values(np.asarray(q, dtype=float)[None, :])[0])

    def values(self, qs: np.ndarray) -> np.ndarray:
        g, _ = self._terms(np.asarray(qs, dtype=float))  # rows broadcast against the limits
        outside = np.any((g <= 0) & self.active, axis=1)
        terms = np.where(self.active, self._span2 / np.where(g > 0, g, 1.0) - 1.0, 0.0)
        return np.where(outside, np.inf, terms.sum(axis=1) / self.n)

    def gradient(self, q: np.ndarray) -> np.ndarray:
        g, dg = self._terms(q)
        if np.any(g[self.active] <= 0):
            return np.full(self.n, np.nan)
        return np.where(self.active, -self._span2 * dg / g**2, 0.0) / self.n

    def hessian(self, q: np.ndarray) -> np.ndarray:
        g, dg = self._terms(q)
        if np.any(g[self.active] <= 0):
            return np.full((self.n, self.n), np.nan)
        # d²/dq² (1/g) = (2 g'² − g g'') / g³ with g'' = −2
        return np.diag(
            np.where(self.active, self._span2 * (2 * dg**2 + 2 * g) / g**3, 0.0) / self.n
        )

    def to_dict(self) -> dict:
        return {"kind": "joint_limits", "lower": self.lower.tolist(), "upper": self.upper.tolist()}
