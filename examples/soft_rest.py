"""A criterion of your own in ten lines, gradient only: nnac run --robot panda --criterion examples/soft_rest.py:SoftRest"""

import numpy as np

from nnac import RedundancyCriterion


class SoftRest(RedundancyCriterion):
    """Ω = Σ (1 − cos(q_k − s_k)) [-]: the start posture s [rad] as a rest posture whose pull fades
    far from it. No Hessian: strategy 2 differentiates the gradient along the null space."""

    @classmethod
    def for_arm(cls, robot, q0):
        return cls(q0)

    def __init__(self, start):
        self.start = np.asarray(start, dtype=float)

    def value(self, q):
        return float(np.sum(1.0 - np.cos(q - self.start)))

    def gradient(self, q):
        return np.sin(q - self.start)
