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


def from_dict(spec: dict) -> RedundancyCriterion:
    """Rebuild a shipped criterion from its ``to_dict()`` (as logs store it).

    Raises:
        ValueError: for a kind that is not shipped (a user's own criterion is not rebuilt).
    """
    kind = spec.get("kind")
    if kind == "joint_displacement":
        return JointDisplacement()
    if kind == "rest_posture":
        return RestPosture(spec["rest"], spec["weights"])
    if kind == "joint_limits":
        return JointLimits(spec["lower"], spec["upper"])
    raise ValueError(f"cannot rebuild criterion {kind!r} from a description")


__all__ = ["JointDisplacement", "JointLimits", "RedundancyCriterion", "RestPosture", "from_dict"]
