"""Distances between the arm and the obstacles, and between the arm's own links (coal, through
Pinocchio), with a broad phase that sends only the pairs that may be near to coal.

:class:`CollisionModel` holds the arm's collision shapes (:mod:`nnac.model.collision_geometry`:
the URDF's collision geometry with meshes as their convex hulls, or capsules along the links where
the URDF gives none) and the obstacles, and two lists of pairs:

* **arm–obstacle pairs**: every arm shape against every obstacle, except the shapes fixed to the
  base (parent joint 0: the base link). No joint moves those, so no posture changes their
  distance: a criterion could do nothing about them, and a start that touches an obstacle with
  the base alone is not the arm's doing.
* **self pairs**: shapes on different bodies that are not parent and child (adjacent links touch
  at their joint by design), base shapes included. Shapes on one body (a locked finger and its
  hand) are never paired.

Per posture (:meth:`CollisionModel.contacts`, :meth:`CollisionModel.near`) the shapes are placed
from a Pinocchio data whose joint placements ``oMi`` are at q (an
:class:`~nnac.model.arm_state.ArmState`'s: no second pass of the kinematics). The broad phase
(:mod:`nnac.model.broad_phase`, compiled) bounds each pair's distance from below by the gap of
the shapes' bounding spheres (coal's local bounding box about its centre), then by that of their
bounding capsules (along a box's longest side, a hull's principal axis), placed with the joint
placements (computed from q where it is given: reading them out of Pinocchio costs more); only the
pairs whose bound is below the distance asked for go to coal. A bound never exceeds the distance,
so no pair within it is missed.

A :class:`Contact` keeps coal's signed distance and witness points in world axes: coal's ``normal``
is the unit vector from the first shape (the arm's, in a self pair the one listed first) toward
the second, ``p2 − p1 = distance · normal`` (inside each other, distance < 0 and the normal still
points out of the first toward the second). :func:`clearances` gives a whole run's minimum
distance, posture by posture, for the log.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from nnac.checks import shown
from nnac.exceptions import StartCollisionError
from nnac.model.broad_phase import joint_placements, near_pairs
from nnac.model.collision_geometry import (
    arm_geometry,
    bounding_capsule,
    bounding_sphere,
    obstacle_object,
)
from nnac.model.distance_derivatives import FEATURE_TOLERANCE, shape_table

#: coal's GJK tolerance for the queries [m]: witness points good to about this much.
GJK_TOLERANCE = 1e-9


@dataclass
class Contact:
    """The nearest points of one pair of shapes at one posture.

    Attributes:
        distance: Signed distance [m] (< 0 where the shapes overlap).
        first, second: The points on the first and the second shape [m], world, (3,) each.
        normal: Unit vector from the first toward the second, world, (3,).
        pair: The pair's index in the model's ``geometry.collisionPairs``.
        shapes: The two shapes' indices in the model's geometry.
    """

    distance: float
    first: np.ndarray
    second: np.ndarray
    normal: np.ndarray
    pair: int
    shapes: tuple[int, int]


class CollisionData:
    """What one user of a :class:`CollisionModel` computes into: coal's data and the bounding
    spheres' world centres. Every query overwrites it."""

    def __init__(self, model: CollisionModel):
        self.geometry = pin.GeometryData(model.geometry)
        for request in self.geometry.distanceRequests:
            request.gjk_tolerance = GJK_TOLERANCE
        self.centres = model.local_centres.copy()  # the base's and the obstacles' stay
        self.kept = np.zeros(len(model.pair_shapes), dtype=np.int64)  # the broad phase's pairs
        self.placements = np.zeros((model.model.njoints, 4, 4))  # the joints', world
        self.segments = model.segments.copy()  # the bounding capsules', world


class CollisionModel:
    """The arm's collision shapes and the obstacles (see the module docstring).

    Args:
        robot: The arm (:class:`~nnac.model.robot.Robot`).
        obstacles: :class:`~nnac.model.obstacles.Obstacle` tuple.

    Attributes:
        geometry: The Pinocchio geometry model: the arm's shapes, then the obstacles.
        approximated: Whether the arm's shapes are capsules along its links (its URDF has none).
        obstacles: The obstacles' shape indices.  obstacle_names: their names.
        obstacle_pairs, self_pairs: Pair indices (into ``geometry.collisionPairs``), (P,) each.
        joints: Each shape's parent joint, (S,).
        link_names: Each shape's link (the name of the frame it hangs from).
        shapes: Each shape's coal geometry.  radii: its bounding radius [m], (S,).
        codes, parameters, vertices, vertex_offsets, tolerances: The shapes as the distance
            derivatives read them (:func:`nnac.model.distance_derivatives.shape_table`).
        shape_placements: Each shape's placement in its parent joint's frame (the world's for an
            obstacle), (S, 4, 4).  pair_first, pair_second: each pair's shapes, (P,) each.
        moved: For each joint id, the joints (velocity indices) that move its body, (J, n) bool.

    Raises:
        UrdfError: for collision geometry that cannot be read or measured.
    """

    def __init__(self, robot, obstacles: tuple = ()):
        self.robot = robot
        self.model = robot.task_kinematics.model
        self.geometry, self.approximated = arm_geometry(robot)
        arm = self.geometry.ngeoms
        for obstacle in obstacles:
            self.geometry.addGeometryObject(obstacle_object(obstacle))
        objects = list(self.geometry.geometryObjects)
        self.obstacles = np.arange(arm, len(objects))
        self.obstacle_names = tuple(obstacle.name for obstacle in obstacles)
        self.joints = np.array([item.parentJoint for item in objects], dtype=np.int64)
        frames = self.model.frames
        self.link_names = tuple(frames[item.parentFrame].name for item in objects[:arm])
        self.link_names += self.obstacle_names
        self.shapes = [item.geometry for item in objects]  # coal's shapes, by index
        self.shape_placements = np.array([item.placement.homogeneous for item in objects])
        self.shape_placements = self.shape_placements.reshape(-1, 4, 4)
        self.codes, self.parameters, self.vertices, self.vertex_offsets = shape_table(self.shapes)
        spheres = [bounding_sphere(item) for item in objects]
        self.local_centres = np.array([centre for centre, _ in spheres]).reshape(-1, 3)
        self.radii = np.array([radius for _, radius in spheres])
        capsules = [bounding_capsule(item) for item in objects]
        self.segments = np.array([ends for ends, _ in capsules]).reshape(-1, 2, 3)
        self.capsule_radii = np.array([radius for _, radius in capsules])
        self.tolerances = FEATURE_TOLERANCE * self.radii
        self.moved = np.zeros((self.model.njoints, self.model.nv), dtype=bool)
        for joint in range(1, self.model.njoints):
            for parent in self.model.supports[joint][1:]:
                self.moved[joint, self.model.joints[parent].idx_v] = True
        self._carried = np.flatnonzero(self.joints != 0).astype(np.int64)  # shapes a joint moves
        self._chain = _chain(self.model)
        pairs = [(a, o) for a in range(arm) if self.joints[a] != 0 for o in self.obstacles]
        count = len(pairs)
        parents = list(self.model.parents)
        pairs += [
            (a, b)
            for a in range(arm)
            for b in range(a + 1, arm)
            if self.joints[a] != self.joints[b]
            and parents[self.joints[a]] != self.joints[b]
            and parents[self.joints[b]] != self.joints[a]
        ]
        for a, b in pairs:
            self.geometry.addCollisionPair(pin.CollisionPair(int(a), int(b)))
        self.obstacle_pairs = np.arange(count, dtype=np.int64)
        self.self_pairs = np.arange(count, len(pairs), dtype=np.int64)
        self.pair_shapes = np.array(pairs, dtype=int).reshape(-1, 2)
        self.pair_lists = [(int(a), int(b)) for a, b in pairs]  # as Python ints, for indexing
        self._first, self._second = self.pair_shapes[:, 0], self.pair_shapes[:, 1]
        self.pair_first, self.pair_second = self._first, self._second
        self._reach = self.radii[self._first] + self.radii[self._second]

    def data(self) -> CollisionData:
        """A :class:`CollisionData` for this model."""
        return CollisionData(self)

    def place(self, data: pin.Data, collision: CollisionData) -> None:
        """Place every shape from ``data``'s joint placements ``oMi`` (at the posture asked about)."""
        self._near(data, collision, self.obstacle_pairs[:0], 0.0)

    def _near(self, data: pin.Data, collision: CollisionData, pairs: np.ndarray, within: float,
              q: np.ndarray | None = None):  # fmt: skip
        """Place the shapes and return the ``pairs`` whose bound is below ``within`` [m]; the joint
        placements compiled from ``q`` where given (the posture of ``data``), else read."""
        pin.updateGeometryPlacements(self.model, data, self.geometry, collision.geometry)
        placements = collision.placements
        if q is not None and self._chain is not None:
            joint_placements(np.asarray(q, dtype=float), *self._chain, placements)
        else:
            for joint, placement in enumerate(data.oMi.tolist()):
                placements[joint] = placement.homogeneous
        count = near_pairs(placements, self.joints, self._carried, self.local_centres,
                           collision.centres, self._first, self._second, self._reach,
                           self.segments, collision.segments, self.capsule_radii, pairs,
                           float(within), collision.kept)  # fmt: skip
        return collision.kept[:count]

    def bounds(self, collision: CollisionData, pairs: np.ndarray) -> np.ndarray:
        """A lower bound [m] on each pair's distance from the bounding spheres, (P,) (after
        :meth:`place`)."""
        first, second = self._first[pairs], self._second[pairs]
        gap = collision.centres[first] - collision.centres[second]
        return np.sqrt(np.einsum("ij,ij->i", gap, gap)) - self._reach[pairs]

    def distance_result(self, collision: CollisionData, pair: int):
        """coal's DistanceResult for one pair (after :meth:`place`), valid until the next query."""
        return pin.computeDistance(self.geometry, collision.geometry, int(pair))

    def near(self, data: pin.Data, collision: CollisionData, pairs: np.ndarray, within: float,
             q: np.ndarray | None = None):  # fmt: skip
        """Place the shapes at the posture of ``data`` (q [rad], (n,), if known: the broad phase
        then computes the joint placements itself, faster than it reads them) and return the
        ``pairs`` (an int64 array) whose broad-phase bound is below ``within`` [m] (a view into
        ``collision``, valid until its next query)."""
        return self._near(data, collision, pairs, within, q)

    def contact(self, collision: CollisionData, pair: int) -> Contact:
        """coal's distance and witness points for one pair (after :meth:`place`)."""
        result = pin.computeDistance(self.geometry, collision.geometry, int(pair))
        first, second = self.pair_shapes[pair]
        return Contact(float(result.min_distance), np.array(result.getNearestPoint1()),
                       np.array(result.getNearestPoint2()), np.array(result.normal), int(pair),
                       (int(first), int(second)))  # fmt: skip

    def contacts(
        self, data: pin.Data, collision: CollisionData, pairs: np.ndarray, within: float
    ) -> list[Contact]:
        """The contacts of the ``pairs`` whose distance is below ``within`` [m], at the posture of
        ``data`` (see the module docstring: only the pairs the broad phase keeps go to coal)."""
        near = self._near(data, collision, np.asarray(pairs, dtype=np.int64), within)
        found = [self.contact(collision, pair) for pair in near]
        return [contact for contact in found if contact.distance < within]

    def nearest(self, data: pin.Data, collision: CollisionData, pairs: np.ndarray) -> Contact:
        """The contact of least distance among ``pairs`` (at least one) at the posture of
        ``data``: pairs in the order of their bounds, until a bound exceeds the least distance."""
        self.place(data, collision)
        bounds = self.bounds(collision, pairs)
        best = None
        for index in np.argsort(bounds):
            if best is not None and bounds[index] >= best.distance:
                break
            contact = self.contact(collision, pairs[index])
            if best is None or contact.distance < best.distance:
                best = contact
        return best

    def describe(self, contact: Contact) -> str:
        """``link 'panda_link4' and obstacle 1`` (or two links) for a contact."""
        first, second = contact.shapes
        other = self.link_names[second]
        where = f"obstacle {shown(other)}" if second in self.obstacles else f"link {shown(other)}"
        return f"link {shown(self.link_names[first])} and {where}"

    def describe_pair(self, pair: int) -> str:
        """``panda_link4–obstacle 1``: the pair's links (or link and obstacle) by name."""
        first, second = self.pair_shapes[pair]
        return f"{self.link_names[first]}–{self.link_names[second]}"


def _chain(model: pin.Model):
    """The joints as :func:`nnac.model.broad_phase.joint_placements` reads them (parents, velocity
    indices, fixed placements, motion subspaces), or None where that pass does not reproduce
    Pinocchio's placements (a joint other than revolute or prismatic of one degree of freedom)."""
    data = model.createData()
    q = pin.neutral(model)
    pin.computeJointJacobians(model, data, q)
    count = model.njoints
    linear, angular = np.zeros((count, 3)), np.zeros((count, 3))
    for joint in range(1, count):
        column = pin.getJointJacobian(model, data, joint, pin.ReferenceFrame.LOCAL)
        motion = np.asarray(column).reshape(6, model.nv)[:, model.joints[joint].idx_v]
        linear[joint], angular[joint] = motion[:3], motion[3:]
    chain = (
        np.array(list(model.parents), dtype=np.int64),
        np.array([0] + [model.joints[j].idx_v for j in range(1, count)], dtype=np.int64),
        np.array([placement.homogeneous for placement in model.jointPlacements]),
        linear,
        angular,
    )
    out = np.zeros((count, 4, 4))
    rng = np.random.default_rng(0)
    for _ in range(3):
        q = rng.uniform(-2.0, 2.0, model.nq)
        pin.forwardKinematics(model, data, q)
        joint_placements(q, *chain, out)
        expected = np.array([placement.homogeneous for placement in data.oMi])
        if not np.allclose(out, expected, atol=1e-9):
            return None
    return chain


def posture_data(robot, q: np.ndarray, data: pin.Data | None = None) -> pin.Data:
    """A data of the arm's kinematic model with its joint placements at q [rad], (n,)."""
    model = robot.task_kinematics.model
    data = model.createData() if data is None else data
    pin.forwardKinematics(model, data, np.asarray(q, dtype=float))
    return data


def clearances(robot, obstacles, qs: np.ndarray, model: CollisionModel | None = None) -> np.ndarray:
    """The arm's clearance at each posture: the least signed distance [m] over the arm–obstacle
    pairs (the base's shapes left out), (N,) for ``qs`` (N, n) [rad]; +inf without obstacles.

    Every arm–obstacle pair goes to coal, in one ``pin.computeDistances`` a posture with the self
    pairs switched off (about 35 µs a posture on the Panda against one sphere). ``model``: the
    :class:`CollisionModel` of ``robot`` and ``obstacles`` where the caller has one (building it
    reads and hulls the meshes), else built here.

    Raises:
        UrdfError: for collision geometry that cannot be read or measured.
    """
    qs = np.atleast_2d(np.asarray(qs, dtype=float))
    if not len(obstacles):
        return np.full(len(qs), np.inf)
    model = CollisionModel(robot, tuple(obstacles)) if model is None else model
    if not model.obstacle_pairs.size:
        return np.full(len(qs), np.inf)
    geometry = model.data().geometry
    for pair in model.self_pairs.tolist():
        geometry.deactivateCollisionPair(pair)
    data = model.model.createData()
    results = geometry.distanceResults
    out = np.empty(len(qs))
    for k, q in enumerate(qs):
        nearest = pin.computeDistances(model.model, data, model.geometry, geometry, q)
        out[k] = results[nearest].min_distance
    return out


def check_start_clear(model: CollisionModel, q0: np.ndarray) -> None:
    """Refuse a start posture at which an arm shape touches or is inside an obstacle.

    Raises:
        StartCollisionError: one line naming the link, the obstacle and the distance.
    """
    if not model.obstacle_pairs.size:
        return
    data = posture_data(model.robot, q0)
    contact = model.nearest(data, model.data(), model.obstacle_pairs)
    if contact.distance <= 0.0:
        first, second = contact.shapes
        raise StartCollisionError(
            model.link_names[first], model.link_names[second], contact.distance
        )
