"""Keep the arm's collision geometry away from the obstacles: Ω = Σ φ(d) over arm–obstacle pairs."""

from __future__ import annotations

from nnac.exceptions import ConfigurationError
from nnac.model.collision import CollisionModel, check_start_clear
from nnac.model.collision_geometry import CAPSULE_SHARE
from nnac.tasks.criteria.distance_barrier import (
    INNER,
    SAFETY,
    STIFFNESS,
    DistanceBarrier,
    check_hessian,
    check_inner,
    check_safety,
    check_stiffness,
)

#: What a ``clearance`` without obstacles is told.
NO_OBSTACLES = (
    "has no obstacle to keep clear of: give [[obstacles]] in the scenario file or "
    "--obstacle sphere:X,Y,Z,R on the command line"
)


class Clearance(DistanceBarrier):
    """Ω = Σ φ(d) over every arm–obstacle pair of :class:`~nnac.model.collision.CollisionModel`
    (the base's shapes left out: no joint moves them), φ the barrier of
    :mod:`nnac.tasks.criteria.distance_barrier`: zero while every link is farther than ``safety``
    from every obstacle, rising as a cubic to half of it and more steeply inside, with a
    curvature bounded at contact.

    The arm's shapes are its URDF's collision geometry (meshes as their convex hulls), or capsules
    along its links where the URDF gives none (:attr:`notes` says so).

    Args:
        robot: The arm (:class:`~nnac.model.robot.Robot`).
        obstacles: The :class:`~nnac.model.obstacles.Obstacle` tuple, at least one.
        safety: s [m], the distance below which the barrier acts.
        start: A start posture [rad], (n,), checked clear of every obstacle; None: not checked.
        stiffness: κ [-] (:data:`~nnac.tasks.criteria.distance_barrier.STIFFNESS`).
        hessian: What J_h is built from, ``"plane"`` or ``"exact"``
            (:class:`~nnac.tasks.criteria.distance_barrier.DistanceBarrier`).
        inner: C_in / C [-], ≥ 1 (:data:`~nnac.tasks.criteria.distance_barrier.INNER`).

    Raises:
        ConfigurationError: no obstacle, a safety that is not a distance in (0, 1] m, an
            unknown hessian, an inner below 1, a stiffness that is not a number > 0.
        StartCollisionError: a start at which a link touches or is inside an obstacle.
        UrdfError: collision geometry that cannot be read.
    """

    def __init__(self, robot, obstacles, safety: float = SAFETY, start=None,
                 stiffness: float = STIFFNESS, hessian: str = "plane",
                 inner: float = INNER):  # fmt: skip
        obstacles = tuple(obstacles)
        if not obstacles:
            raise ConfigurationError("clearance", NO_OBSTACLES)
        safety = check_safety(safety, "clearance")
        hessian = check_hessian(hessian, "clearance")
        inner = check_inner(inner, "clearance")
        stiffness = check_stiffness(stiffness, "clearance")
        collision = CollisionModel(robot, obstacles)
        if start is not None:
            check_start_clear(collision, start)
        super().__init__(robot, collision, collision.obstacle_pairs, safety, stiffness, hessian,
                         inner)  # fmt: skip
        self.obstacles = obstacles
        if collision.approximated:
            radius = CAPSULE_SHARE * self.length
            self.notes = (
                f"clearance: {robot.name}'s URDF has no collision geometry; its links are "
                f"capsules from joint to joint of radius {radius:.3g} m "
                f"({100 * CAPSULE_SHARE:g} % of its reach)",
            )

    def to_dict(self) -> dict:
        return {
            "kind": "clearance",
            **self.barrier_dict(),
            "obstacles": [obstacle.to_dict() for obstacle in self.obstacles],
        }
