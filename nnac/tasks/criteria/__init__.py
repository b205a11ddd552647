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

from nnac.checks import shown
from nnac.exceptions import ConfigurationError
from nnac.tasks.criteria.arm_criterion import ArmCriterion
from nnac.tasks.criteria.base import RedundancyCriterion
from nnac.tasks.criteria.clearance import Clearance
from nnac.tasks.criteria.distance_barrier import DistanceBarrier
from nnac.tasks.criteria.joint_displacement import JointDisplacement
from nnac.tasks.criteria.joint_limits import JointLimits
from nnac.tasks.criteria.limit_guard import LimitGuard
from nnac.tasks.criteria.manipulability import Manipulability
from nnac.tasks.criteria.rest_posture import RestPosture
from nnac.tasks.criteria.self_collision import SelfCollision
from nnac.tasks.criteria.weighted_sum import WeightedSum

#: The shipped criteria that read the arm, by kind, with how to build one.
ARM_KINDS = {"manipulability": "Manipulability(robot.task_kinematics)"}


def from_dict(spec: dict) -> RedundancyCriterion:
    """Rebuild a shipped criterion from its ``to_dict()`` (as logs store it).

    Raises:
        ConfigurationError: for a kind that is not shipped (a user's own criterion is not rebuilt),
            one that reads the arm (:data:`ARM_KINDS`, ``clearance``, ``self_collision``: its
            description holds no arm, nor collision geometry), or a description that lacks its
            parameters.
    """
    kind = spec.get("kind")
    try:
        if kind == "joint_displacement":
            return JointDisplacement()
        if kind == "rest_posture":
            return RestPosture(spec["rest"], spec["weights"])
        if kind == "joint_limits":
            return JointLimits(spec["lower"], spec["upper"])
        if kind == "limit_guard":
            base = from_dict(spec["base"])
            keys = ("lower", "upper", "start", "share", "weights")
            return LimitGuard(base, *(spec[key] for key in keys))
        if kind == "weighted_sum":
            return WeightedSum([from_dict(term) for term in spec["terms"]], spec["weights"])
        if kind in ARM_KINDS:
            raise ConfigurationError(
                "criterion", f"{shown(kind)} reads the arm's kinematics and cannot be rebuilt from its "
                f"description alone: build it for the arm ({ARM_KINDS[kind]}) and attach it to "
                "the log (SimulationLog.attach_criterion)",
            )  # fmt: skip
    except KeyError as missing:
        raise ConfigurationError(
            "criterion", f"the {shown(kind)} description lacks {missing}"
        ) from None
    raise ConfigurationError(
        "criterion", f"cannot rebuild criterion {shown(kind)} from a description"
    )


__all__ = [
    "ArmCriterion",
    "Clearance",
    "DistanceBarrier",
    "JointDisplacement",
    "JointLimits",
    "LimitGuard",
    "Manipulability",
    "RedundancyCriterion",
    "RestPosture",
    "SelfCollision",
    "WeightedSum",
    "from_dict",
]
