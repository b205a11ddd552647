"""Where the Meshcat viewer looks, and against what: the camera aimed at the arm's start posture, on
a light background."""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def joint_points(robot, q: np.ndarray) -> np.ndarray:
    """Every joint's origin and the tool frame's at q [rad], world [m], shape (njoints + 1, 3)."""
    model, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(model, data, q)
    points = [data.oMi[k].translation for k in range(model.njoints)]
    points.append(data.oMf[robot.tool_frame_id].translation)
    return np.array(points)


def aim_camera(meshcat, robot) -> None:
    """Set the background and look at ``robot``'s start posture: from −y for a planar x–z task,
    obliquely otherwise (``meshcat``: a :class:`meshcat.Visualizer`)."""
    meshcat["/Background"].set_property("top_color", [1.0, 1.0, 1.0])
    meshcat["/Background"].set_property("bottom_color", [0.85, 0.88, 0.92])
    points = joint_points(robot, robot.start_posture)
    target = 0.5 * (points.min(axis=0) + points.max(axis=0))
    size = max(float(np.ptp(points, axis=0).max()), 0.5)
    if set(robot.axes) <= {"x", "z"}:
        offset = np.array([0.0, -1.9, 0.15]) * size
    else:
        offset = np.array([1.1, -1.3, 0.6]) * size
    transform = np.eye(4)
    transform[:3, 3] = target  # the orbit controls turn about the camera node's origin
    meshcat["/Cameras/default"].set_transform(transform)
    # the camera's own position lives in three.js's y-up frame: (x, z, −y)
    meshcat["/Cameras/default/rotated/<object>"].set_property(
        "position", [float(offset[0]), float(offset[2]), float(-offset[1])]
    )
