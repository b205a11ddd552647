"""Redundancy criteria Ω(q) for strategy 2 (one class per file).

A new criterion subclasses :class:`RedundancyCriterion` and implements ``value`` and ``gradient``::

    class ElbowUp(RedundancyCriterion):
        def value(self, q):
            return 0.5 * (q[1] - 1.0) ** 2

        def gradient(self, q):
            g = np.zeros_like(q)
            g[1] = q[1] - 1.0
            return g
"""

from nnac.criteria.base import RedundancyCriterion
from nnac.criteria.joint_displacement import JointDisplacement
from nnac.criteria.joint_limits import JointLimits
from nnac.criteria.rest_posture import RestPosture

__all__ = ["JointDisplacement", "JointLimits", "RedundancyCriterion", "RestPosture"]
