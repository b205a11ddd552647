"""Keep the arm's links away from each other: Ω = Σ φ(d) over pairs of its own links."""

from __future__ import annotations

import numpy as np

from nnac.model.collision import CollisionModel, posture_data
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


class SelfCollision(DistanceBarrier):
    """Ω = Σ φ(d) over pairs of the arm's own collision shapes, φ the barrier of
    :mod:`nnac.tasks.criteria.distance_barrier`.

    The pairs are the collision model's self pairs (:class:`~nnac.model.collision.CollisionModel`:
    shapes on different bodies that are not parent and child; shapes of one body, a locked
    finger and its hand, never), less every pair already closer than ``safety`` at the start
    posture: such links sit that close by design (a wrist's links around their joints), and a
    barrier on them would push the arm away from its own start. :attr:`left_out` names them and
    :attr:`notes` counts them.

    Args:
        robot: The arm (:class:`~nnac.model.robot.Robot`).
        safety: s [m], the distance below which the barrier acts.
        start: The start posture [rad], (n,) (the robot's by default).
        stiffness: κ [-] (:data:`~nnac.tasks.criteria.distance_barrier.STIFFNESS`).
        hessian: What J_h is built from, ``"plane"`` or ``"exact"``
            (:class:`~nnac.tasks.criteria.distance_barrier.DistanceBarrier`).
        inner: C_in / C [-], ≥ 1 (:data:`~nnac.tasks.criteria.distance_barrier.INNER`).

    Raises:
        ConfigurationError: a safety that is not a distance in (0, 1] m, an unknown hessian,
            an inner below 1, a stiffness that is not a number > 0.
        UrdfError: collision geometry that cannot be read.
    """

    def __init__(self, robot, safety: float = SAFETY, start=None, stiffness: float = STIFFNESS,
                 hessian: str = "plane", inner: float = INNER):  # fmt: skip
        safety = check_safety(safety, "self_collision")
        hessian = check_hessian(hessian, "self_collision")
        inner = check_inner(inner, "self_collision")
        stiffness = check_stiffness(stiffness, "self_collision")
        collision = CollisionModel(robot)
        start = robot.start_posture if start is None else np.asarray(start, dtype=float)
        data = posture_data(robot, start)
        near = {c.pair for c in collision.contacts(data, collision.data(), collision.self_pairs,
                                                   safety)}  # fmt: skip
        pairs = [p for p in collision.self_pairs.tolist() if p not in near]
        super().__init__(robot, collision, pairs, safety, stiffness, hessian, inner)
        self.left_out = tuple(collision.describe_pair(p) for p in sorted(near))
        notes = []
        if near:
            notes.append(
                f"self_collision: {len(near)} of {collision.self_pairs.size} pairs of links are "
                f"closer than {safety:g} m at the start and left out (as {self.left_out[0]})"
            )
        if collision.approximated:
            notes.append(
                f"self_collision: {robot.name}'s URDF has no collision geometry; its links are "
                f"capsules from joint to joint of radius {CAPSULE_SHARE * self.length:.3g} m"
            )
        self.notes = tuple(notes)

    def to_dict(self) -> dict:
        return {"kind": "self_collision", **self.barrier_dict(), "left_out": list(self.left_out)}
