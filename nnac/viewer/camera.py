"""Where the Meshcat viewer looks, and against what: the camera aimed at the arm's start posture, on
a light background.

Meshcat's orbit controls always look at the world's origin (three.js's ``lookAt`` of their target,
which stays at (0, 0, 0)), whatever the camera node's transform. Moving the camera alone therefore
left the arm's base at the picture's centre and a tall arm half out of it (a screenshot of the
Panda showed little but its base). So the scene is moved instead: everything nnac draws, the grid
and the axes are shifted by −(the arm's middle), which puts that middle at the origin the camera
looks at, and the camera sits at an offset from it.
"""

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


def aim_camera(meshcat, robot, root: str = "nnac") -> None:
    """Set the background and look at the middle of ``robot``'s start posture: from −y for a planar
    x–z task, obliquely otherwise (``meshcat``: a :class:`meshcat.Visualizer`; ``root``: the node
    the arm and its drawings hang under, shifted with the grid and the axes)."""
    meshcat["/Background"].set_property("top_color", [1.0, 1.0, 1.0])
    meshcat["/Background"].set_property("bottom_color", [0.85, 0.88, 0.92])
    points = joint_points(robot, robot.start_posture)
    target = 0.5 * (points.min(axis=0) + points.max(axis=0))
    size = max(float(np.ptp(points, axis=0).max()), 0.5)
    if set(robot.axes) <= {"x", "z"}:
        offset = np.array([0.0, -1.9, 0.15]) * size
    else:
        offset = np.array([1.1, -1.3, 0.6]) * size
    shift = np.eye(4)
    shift[:3, 3] = -target
    for node in (root, "/Grid", "/Axes"):
        meshcat[node].set_transform(shift)
    meshcat["/Cameras/default"].set_transform(np.eye(4))
    # the camera's own position lives in three.js's y-up frame: (x, z, −y)
    meshcat["/Cameras/default/rotated/<object>"].set_property(
        "position", [float(offset[0]), float(offset[2]), float(-offset[1])]
    )
