"""The arm's reach: a sphere that bounds every position its tool frame can take."""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def reach(robot) -> tuple[np.ndarray, float]:
    """A sphere that contains every position the tool can take: centre (3,) [m] and radius [m].

    The centre is the first joint's origin; the radius adds up the distances between successive joint
    origins, the tool frame's offset from the last joint, and the travel of prismatic joints.
    """
    model = robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    centre = data.oMi[1].translation.copy()
    radius = 0.0
    for joint_id in range(2, model.njoints):
        radius += float(np.linalg.norm(model.jointPlacements[joint_id].translation))
    radius += float(np.linalg.norm(model.frames[robot.tool_frame_id].placement.translation))
    for index, joint in enumerate(model.joints[1:]):
        if "Prismatic" in joint.shortname() or joint.shortname().startswith("JointModelP"):
            travel = max(abs(robot.lower_limits[index]), abs(robot.upper_limits[index]))
            if np.isfinite(travel):
                radius += travel
    return centre, radius
