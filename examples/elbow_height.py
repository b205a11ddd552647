"""A criterion that reads the arm: keep one joint's origin (the elbow) at a height.

    nnac run --robot panda --criterion "rest_posture+examples/elbow_height.py:ElbowHeight"

Alone it pins one coordinate and leaves the other self-motions free (its Hessian has rank one), so
it is summed with the rest posture, which holds them.
"""

from __future__ import annotations

import numpy as np

from nnac.tasks.criteria import ArmCriterion


class ElbowHeight(ArmCriterion):
    """Ω = ½ (z − height)² / s², z the world height [m] of joint ``joint``'s origin, s = 0.1 m.

    Args:
        kinematics: The arm's task kinematics (``robot.task_kinematics``).
        joint: The Pinocchio joint index (1 … n) whose origin is held; the middle one by default.
        height: The height it is held at [m].

    From a scenario or the command line (:meth:`for_arm`), the height defaults to the joint's
    height at the start posture plus ``raise_by`` [m], 5 cm.
    """

    SCALE = 0.1  # [m]: Ω is dimensionless, one unit at 10 cm off

    @classmethod
    def for_arm(cls, robot, q0, joint=None, height=None, raise_by=0.05):
        criterion = cls(robot.task_kinematics, joint, 0.0)
        if height is None:
            height = criterion.state(q0).data.oMi[criterion.joint].translation[2] + raise_by
        criterion.height = float(height)
        return criterion

    def __init__(self, kinematics, joint=None, height=0.5):
        super().__init__(kinematics)
        self.joint = 1 + kinematics.n // 2 if joint is None else int(joint)
        self.height = float(height)

    def value_at(self, arm) -> float:
        z = arm.data.oMi[self.joint].translation[2]
        return 0.5 * ((z - self.height) / self.SCALE) ** 2

    def gradient_at(self, arm) -> np.ndarray:
        origin = arm.data.oMi[self.joint].translation  # placed by the task's own pass
        dz = arm.point_jacobian(self.joint, origin)[2]  # ∂z/∂q, (n,)
        return (origin[2] - self.height) / self.SCALE**2 * dz

    def hessian_at(self, arm) -> np.ndarray:
        origin = arm.data.oMi[self.joint].translation
        dz = arm.point_jacobian(self.joint, origin)[2]
        d2z = arm.point_jacobian_derivatives(self.joint, origin)[:, 2, :]  # ∂²z/∂q_j∂q_k
        return (np.outer(dz, dz) + (origin[2] - self.height) * d2z) / self.SCALE**2

    def to_dict(self) -> dict:
        return {"kind": "elbow_height", "joint": self.joint, "height": self.height}
