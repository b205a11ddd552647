"""Criteria of your own for strategy 2, named from the command line or a scenario file.

    nnac run --strategy augmented --criterion examples/elbow_criterion.py:ElbowAt
    nnac run --strategy augmented --criterion examples/elbow_criterion.py:MidRange

or in a scenario file (a relative path is taken from the file's folder), with parameters::

    [strategy]
    kind = "augmented"
    criterion = { name = "elbow_criterion.py:ElbowAt", target = 1.0 }

nnac executes this file as Python code, as any import does, and checks each criterion at the start
posture (its gradient against differences of its value, its Hessian against differences of its
gradient) before the run.
"""

from __future__ import annotations

import numpy as np

from nnac import RedundancyCriterion


class ElbowAt(RedundancyCriterion):
    """Ω = ½ (q₂ − target)²: the self-motion brings joint 2 to ``target`` [rad]."""

    def __init__(self, target: float = 1.2):
        self.target = float(target)

    def value(self, q: np.ndarray) -> float:
        return 0.5 * (q[1] - self.target) ** 2

    def gradient(self, q: np.ndarray) -> np.ndarray:
        gradient = np.zeros_like(q)
        gradient[1] = q[1] - self.target
        return gradient

    def hessian(self, q: np.ndarray) -> np.ndarray:
        # exact and cheap: without it, J_h differentiates the gradient, 2(n − m) calls a step
        hessian = np.zeros((q.size, q.size))
        hessian[1, 1] = 1.0
        return hessian

    def to_dict(self) -> dict:
        return {"kind": "elbow_at", "target": self.target}


class MidRange(RedundancyCriterion):
    """Ω = ½ Σ_j ((q_j − m_j) / r_j)²: every joint toward the middle m_j of its range r_j [rad],
    read from the arm (``for_arm``); a joint without limits is measured from its start, over 1 rad."""

    def __init__(self, middle, span):
        self.middle = np.asarray(middle, dtype=float)
        self.span = np.asarray(span, dtype=float)
        self.n = self.middle.size

    @classmethod
    def for_arm(cls, robot, q0: np.ndarray) -> MidRange:
        lower, upper = robot.lower_limits, robot.upper_limits
        bounded = np.isfinite(lower) & np.isfinite(upper)
        middle = np.where(bounded, 0.5 * (lower + upper), q0)
        span = np.where(bounded, upper - lower, 1.0)
        return cls(middle, span)

    def value(self, q: np.ndarray) -> float:
        return 0.5 * float(np.sum(((q - self.middle) / self.span) ** 2))

    def gradient(self, q: np.ndarray) -> np.ndarray:
        return (q - self.middle) / self.span**2

    def hessian(self, q: np.ndarray) -> np.ndarray:
        return np.diag(1.0 / self.span**2)

    def to_dict(self) -> dict:
        return {"kind": "mid_range", "middle": self.middle.tolist(), "span": self.span.tolist()}
