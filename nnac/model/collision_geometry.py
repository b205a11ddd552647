"""The shapes the distance queries use: the arm's collision geometry, or capsules along its links,
and the obstacles, as coal shapes in one Pinocchio geometry model.

* **The URDF's collision geometry**, built for the reduced model (locked joints' links carried by
  the joint they are locked to) with meshes resolved as for the visuals
  (:func:`nnac.model.pinocchio_model.build_geometry`). Every mesh is replaced by its **convex hull**
  (coal's ``Convex``): coal measures a mesh as a surface, so an obstacle inside a link reads a
  positive distance to the link's skin, whereas a hull is a solid (a negative distance inside, by
  GJK/EPA) and costs 4–8 µs a query against 15–150 µs for the mesh. The hull contains the mesh,
  so its distances are never larger than the mesh's: the same for convex meshes (the Panda's
  agree to 1e-16 m), up to the depth of the concavities otherwise (about 4 cm on the xArm7's).
  A URDF cylinder becomes the prism of :data:`PRISM_SIDES` sides around it (its hull: the
  distance derivatives need shapes made of points, edges and faces, or spheres and capsules).
* **An arm without collision geometry** (a URDF that gives none, the planar3r preset) gets a
  documented approximation: a capsule from each joint's origin to the next joint's origin (the
  last joint's to the tool frame, where the tool frame is on it), of radius :data:`CAPSULE_SHARE`
  of the arm's reach (:func:`nnac.model.reach.reach`). Coincident origins give a sphere. The base
  has no capsule.
* **Obstacles** (:class:`~nnac.model.obstacles.Obstacle`): coal's ``Sphere``, ``Box`` (full edge
  lengths, world axes) and ``Capsule`` (coal's lies along its local z: a rotation takes z to the
  obstacle's axis), fixed to the world (parent joint 0).
"""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin

from nnac.checks import shown
from nnac.exceptions import UrdfError
from nnac.model.obstacles import Obstacle
from nnac.model.pinocchio_model import build_geometry
from nnac.model.reach import reach

#: Radius of the approximating capsules, as a share of the arm's reach [-].
CAPSULE_SHARE = 0.025
#: Sides of the prism that stands for a URDF cylinder (circumscribed: it contains the cylinder).
PRISM_SIDES = 24
#: The Qhull options for the hulls (triangulated output).
QHULL = "Qt"


def arm_geometry(robot) -> tuple[pin.GeometryModel, bool]:
    """The arm's collision shapes for its reduced model, and whether they approximate the arm
    (capsules along the links, for an arm whose URDF gives no collision geometry).

    Args:
        robot: The arm (:class:`~nnac.model.robot.Robot`).

    Raises:
        UrdfError: for a mesh that cannot be found or read, or a collision shape nnac does not
            measure.
    """
    geometry = build_geometry(
        robot.description, robot.package_dirs, robot.locked_joints, pin.GeometryType.COLLISION
    )
    if geometry.ngeoms == 0:
        return link_capsules(robot), True
    for item in geometry.geometryObjects:
        item.geometry = measurable(item.geometry, item.name, robot.description.path)
    return geometry, False


def measurable(shape, name: str, path=None):
    """``shape`` as the distance derivatives take it: spheres, capsules, boxes and convex shapes
    as they are, a mesh as its convex hull, a cylinder as its circumscribed prism.

    Raises:
        UrdfError: for any other shape (a cone, an ellipsoid, a height field), and for a mesh whose
            hull coal cannot hold (:func:`mesh_hull`).
    """
    if isinstance(shape, (coal.Sphere, coal.Capsule, coal.Box, coal.ConvexBase)):
        return shape
    if isinstance(shape, coal.BVHModelBase):
        return mesh_hull(shape, name, path)
    if isinstance(shape, coal.Cylinder):
        angles = 2 * np.pi * np.arange(PRISM_SIDES) / PRISM_SIDES
        radius = shape.radius / np.cos(np.pi / PRISM_SIDES)  # circumscribed
        points = coal.StdVec_Vec3s()
        for z in (-shape.halfLength, shape.halfLength):
            for angle in angles:
                points.append(np.array([radius * np.cos(angle), radius * np.sin(angle), z]))
        return coal.Convex.convexHull(points, True, QHULL)
    raise UrdfError(
        f"collision geometry {shown(name)} is a {type(shape).__name__}, which nnac does not measure "
        "(it measures boxes, spheres, cylinders, capsules and meshes)",
        path,
    )


def mesh_hull(mesh, name: str, path=None):
    """A mesh's convex hull, triangulated; where coal cannot hold that (a hull vertex with more
    neighbours than the 255 it stores, as at the apex of a fine cone), with Qhull's merged,
    polygonal facets instead. The distances are the hull's either way (GJK reads
    the vertices; the distance derivatives read the vertices too).

    Raises:
        UrdfError: naming the mesh, where neither hull can be built.
    """
    try:
        mesh.buildConvexHull(True, QHULL)
    except RuntimeError:
        try:
            mesh.buildConvexHull(False, "")
        except RuntimeError as error:
            reason = str(error).strip().splitlines()[-1].removeprefix("message: ")
            raise UrdfError(
                f"collision mesh {shown(name)}: coal cannot build its convex hull ({reason}); "
                "simplify the mesh or give the link a box, sphere, cylinder or capsule",
                path,
            ) from None
    return mesh.convex


def link_capsules(robot) -> pin.GeometryModel:
    """Capsules along the arm's links, of radius :data:`CAPSULE_SHARE` of its reach (see the module
    docstring)."""
    model = robot.model
    radius = CAPSULE_SHARE * reach(robot)[1]
    tool = model.frames[robot.tool_frame_id]
    geometry = pin.GeometryModel()
    for joint in range(1, model.njoints):
        children = [k for k in range(1, model.njoints) if model.parents[k] == joint]
        if children:
            end = model.jointPlacements[children[0]].translation
        elif tool.parentJoint == joint:
            end = tool.placement.translation
        else:
            continue
        geometry.addGeometryObject(_capsule_object(
            f"{model.names[joint]}_capsule", joint, _body_frame(model, joint), np.zeros(3),
            np.asarray(end, dtype=float), radius,
        ))  # fmt: skip
    return geometry


def _body_frame(model: pin.Model, joint: int) -> int:
    """The frame of the link that joint ``joint`` carries (its body frame, else its joint frame)."""
    for index, frame in enumerate(model.frames):
        if frame.parentJoint == joint and frame.type == pin.FrameType.BODY:
            return index
    return model.getFrameId(model.names[joint])


def _capsule_object(name, joint, frame, start, end, radius) -> pin.GeometryObject:
    """A capsule of ``radius`` [m] from ``start`` to ``end`` [m] in joint ``joint``'s frame."""
    axis = end - start
    length = float(np.linalg.norm(axis))
    rotation = _rotation_to(axis / length) if length > 0 else np.eye(3)
    placement = pin.SE3(rotation, 0.5 * (start + end))
    return pin.GeometryObject(name, joint, frame, placement, coal.Capsule(radius, length))


def _rotation_to(axis: np.ndarray) -> np.ndarray:
    """A rotation that takes the z axis to the unit vector ``axis``."""
    return pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), axis).matrix()


def obstacle_object(obstacle: Obstacle) -> pin.GeometryObject:
    """The obstacle as a geometry object fixed to the world (parent joint and frame 0)."""
    center = np.asarray(obstacle.center, dtype=float)
    if obstacle.shape == "sphere":
        shape, rotation = coal.Sphere(obstacle.radius), np.eye(3)
    elif obstacle.shape == "box":
        shape, rotation = coal.Box(*obstacle.size), np.eye(3)
    else:
        shape = coal.Capsule(obstacle.radius, obstacle.length)
        rotation = _rotation_to(np.asarray(obstacle.axis, dtype=float))
    return pin.GeometryObject(obstacle.name, 0, 0, pin.SE3(rotation, center), shape)


def bounding_sphere(item: pin.GeometryObject) -> tuple[np.ndarray, float]:
    """A sphere that contains the object: its centre in the parent joint's frame [m], (3,), and its
    radius [m] (coal's local bounding box, placed)."""
    shape = item.geometry
    if isinstance(shape, coal.Capsule):  # tighter than its box's
        return item.placement.translation.copy(), float(shape.halfLength + shape.radius)
    shape.computeLocalAABB()
    centre = item.placement.act(np.asarray(shape.aabb_center, dtype=float))
    return centre, float(shape.aabb_radius)


def bounding_capsule(item: pin.GeometryObject) -> tuple[np.ndarray, float]:
    """A capsule that contains the object: its segment's ends in the parent joint's frame [m],
    (2, 3), and its radius [m]. A sphere's is its centre; a capsule's itself; a box's along its
    longest side; a convex shape's along its vertices' principal axis, from the least to the
    largest projection, with the largest distance from that axis."""
    shape, placement = item.geometry, item.placement
    if isinstance(shape, coal.Sphere):
        ends, radius = np.zeros((2, 3)), float(shape.radius)
    elif isinstance(shape, coal.Capsule):
        ends = np.array([[0.0, 0.0, -shape.halfLength], [0.0, 0.0, shape.halfLength]])
        radius = float(shape.radius)
    elif isinstance(shape, coal.Box):
        half = np.asarray(shape.halfSide, dtype=float)
        longest = int(np.argmax(half))
        ends = np.zeros((2, 3))
        ends[0, longest], ends[1, longest] = -half[longest], half[longest]
        radius = float(np.sqrt(np.sum(np.delete(half, longest) ** 2)))
    else:
        points = np.asarray(shape.points(), dtype=float)
        middle = points.mean(axis=0)
        axis = np.linalg.svd(points - middle, full_matrices=False)[2][0]
        along = (points - middle) @ axis
        across = points - middle - np.outer(along, axis)
        ends = middle + np.outer([along.min(), along.max()], axis)
        radius = float(np.sqrt(np.max(np.sum(across**2, axis=1))))
    return np.array([placement.act(end) for end in ends]), radius
