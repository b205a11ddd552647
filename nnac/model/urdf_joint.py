"""One joint of a URDF file, as the file gives it."""

from __future__ import annotations

from dataclasses import dataclass

#: Joint types nnac can control: one real coordinate per joint.
MOVABLE_JOINT_TYPES = ("revolute", "continuous", "prismatic")


@dataclass(frozen=True)
class UrdfJoint:
    """One joint of a URDF file, as the file gives it.

    A missing or non-positive ``effort`` (the URDF default is 0) means "no limit given", not "no
    torque": ``effort`` is then inf and ``effort_given`` False. Equal lower and upper limits (the URDF
    default, 0 and 0, where a file leaves them out) likewise mean "no position limits given".
    """

    name: str
    type: str  # revolute, continuous, prismatic, fixed, ...
    parent: str  # parent link name
    child: str  # child link name
    effort: float  # effort limit [N·m or N], inf where the file gives none
    lower: float  # lower position limit [rad or m], -inf where none
    upper: float  # upper position limit [rad or m], +inf where none
    effort_given: bool = True  # False where the file gives no (or a non-positive) effort limit
    limits_given: bool = True  # False where the file gives no (or an empty) position range
    mimics: str | None = None  # the joint its <mimic> element names, None for an ordinary joint

    @property
    def movable(self) -> bool:
        """True for the joint types that add one coordinate to the model."""
        return self.type in MOVABLE_JOINT_TYPES
