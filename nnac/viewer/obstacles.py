"""The scenario's obstacles in a Meshcat scene: spheres, boxes and capsules, semi-transparent purple.

Each obstacle (:class:`~nnac.model.obstacles.Obstacle`) is one node under ``/nnac/obstacles/``, named
after it (``obstacle 1`` is ``/nnac/obstacles/obstacle_1``) and placed at its centre: a sphere or a
box is that node's object; a capsule is a cylinder and two end spheres under it. Meshcat's cylinder
lies along its local y axis, so a capsule's node is turned to take y onto the capsule's axis.

The obstacles of a run travel in its log (``metadata["scenario"]["obstacles"]``, the scenario
file's tables), so that a replay or an exported page of a saved run draws them too
(:func:`logged_obstacles`).
"""

from __future__ import annotations

import re

import numpy as np

from nnac.exceptions import ConfigurationError, ViewerError
from nnac.model.obstacles import Obstacle, obstacles_from_tables

#: The obstacles' colour (0xRRGGBB), unlike any the viewer draws the arm, its path or its bars in,
#: and their opacity: the arm shows through them.
COLOUR = 0x9467BD
OPACITY = 0.4
#: The node every obstacle hangs under, below the viewer's root.
NODE = "obstacles"


def node_name(obstacle: Obstacle) -> str:
    """The Meshcat node name of an obstacle: its name with anything but letters, digits, ``.``,
    ``-`` and ``_`` made ``_`` (``obstacle 1`` → ``obstacle_1``)."""
    return re.sub(r"[^A-Za-z0-9._-]", "_", obstacle.name)


def y_onto(axis) -> np.ndarray:
    """The rotation (3, 3) that takes the y axis onto the unit vector ``axis`` (3,), by the
    shortest turn (half a turn about x for −y)."""
    y, a = np.array([0.0, 1.0, 0.0]), np.asarray(axis, dtype=float)
    cross, cos = np.cross(y, a), float(y @ a)
    if cos < -1.0 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])
    skew = np.array([[0.0, -cross[2], cross[1]], [cross[2], 0.0, -cross[0]],
                     [-cross[1], cross[0], 0.0]])  # fmt: skip
    return np.eye(3) + skew + skew @ skew / (1.0 + cos)


def draw_obstacles(node, obstacles) -> None:
    """Draw ``obstacles`` under the Meshcat node ``node`` (a :class:`meshcat.Visualizer` at
    ``/nnac/obstacles``), replacing whatever it held; one child per obstacle, two of the same name
    told apart by their number."""
    import meshcat.geometry as mg

    node.delete()
    material = mg.MeshPhongMaterial(color=COLOUR, opacity=OPACITY, transparent=True)
    used: set[str] = set()
    for k, obstacle in enumerate(obstacles, start=1):
        name = node_name(obstacle)
        name = name if name not in used else f"{name}-{k}"
        used.add(name)
        child = node[name]
        transform = np.eye(4)
        transform[:3, 3] = obstacle.center
        if obstacle.shape == "sphere":
            child.set_object(mg.Sphere(obstacle.radius), material)
        elif obstacle.shape == "box":
            child.set_object(mg.Box(list(obstacle.size)), material)
        else:
            transform[:3, :3] = y_onto(obstacle.axis)
            child["cylinder"].set_object(mg.Cylinder(obstacle.length, obstacle.radius), material)
            for end, sign in (("end_a", 1.0), ("end_b", -1.0)):
                child[end].set_object(mg.Sphere(obstacle.radius), material)
                cap = np.eye(4)
                cap[1, 3] = sign * obstacle.length / 2
                child[end].set_transform(cap)
        child.set_transform(transform)


def logged_obstacles(metadata: dict) -> tuple[Obstacle, ...]:
    """The obstacles a log's metadata holds (none for a log without, or from before them).

    Raises:
        ViewerError: obstacles the log holds that are not obstacles, in one line.
    """
    scenario = metadata.get("scenario") if isinstance(metadata, dict) else None
    tables = scenario.get("obstacles", ()) if isinstance(scenario, dict) else ()
    try:
        return obstacles_from_tables(tables)
    except ConfigurationError as error:
        raise ViewerError(f"the log's scenario has unusable obstacles: {error}") from None
