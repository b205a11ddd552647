"""The witness-plane Hessian that J_h is built from for the distance barriers: that it is the
Hessian of n·(p₂ − p₁) with the normal fixed in the world and both witness points held on their
bodies (against central differences of that function, computed here from Pinocchio's kinematics alone),
that it moves continuously where the exact ∇²d jumps (a link sliding past a sphere), and that the
criteria give it to J_h while their ``hessian`` stays exact."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest
from conftest import joint_origin, load_robot, random_arm

import nnac
from nnac.exceptions import ConfigurationError
from nnac.model.collision import CollisionModel
from nnac.model.distance_derivatives import pair_derivatives
from nnac.model.obstacles import Obstacle
from nnac.tasks.criteria import Clearance, RedundancyCriterion, SelfCollision, WeightedSum

STEP = 1e-6
#: |plane − difference| allowed (a wrong or missing term is O(0.1)).
TOLERANCE = 1e-6


def _state(robot, model: CollisionModel, q: np.ndarray):
    kinematics = robot.task_kinematics
    arm = kinematics.arm_state(q, kinematics.model.createData())
    collision = model.data()
    model.place(arm.data, collision)
    return arm, collision


def _frozen_plane_gradient(robot, joints, locals_, normal, q: np.ndarray) -> np.ndarray:
    """∇ of n·(p₂(q) − p₁(q)), each p_i a point fixed to body ``joints[i]`` at ``locals_[i]``
    (its joint's frame; joint 0 the world), n fixed: Σ ±J_pᵢᵀ n from Pinocchio's joint Jacobians."""
    model = robot.task_kinematics.model
    data = model.createData()
    pin.computeJointJacobians(model, data, q)
    gradient = np.zeros(robot.n)
    for sign, joint, local in zip((-1.0, 1.0), joints, locals_):
        if joint == 0:
            continue
        placement = data.oMi[joint]
        point = placement.act(local)
        jacobian = pin.getJointJacobian(model, data, joint, pin.ReferenceFrame.WORLD)
        # the velocity of the world point: v + ω × p (WORLD joint Jacobians)
        linear = jacobian[:3] + np.cross(jacobian[3:].T, point).T
        gradient += sign * linear.T @ normal
    return gradient


def _check_plane(robot, model: CollisionModel, pairs, q: np.ndarray, within: float) -> int:
    arm, collision = _state(robot, model, q)
    checked = 0
    for pair in pairs:
        contact = model.contact(collision, pair)
        if not 1e-3 < contact.distance < within:
            continue
        _, gradient, plane = pair_derivatives(arm, model, collision, pair, plane=True)
        _, exact_gradient, _ = pair_derivatives(arm, model, collision, pair)
        joints = [int(model.joints[shape]) for shape in contact.shapes]
        placements = [arm.data.oMi[j] if j else pin.SE3.Identity() for j in joints]
        locals_ = [p.actInv(w) for p, w in zip(placements, (contact.first, contact.second))]
        normal = np.array(contact.normal, dtype=float)
        frozen = _frozen_plane_gradient(robot, joints, locals_, normal, q)
        np.testing.assert_allclose(gradient, exact_gradient, atol=1e-9)  # same ∇d
        np.testing.assert_allclose(gradient, frozen, atol=1e-9)
        columns = [
            (_frozen_plane_gradient(robot, joints, locals_, normal, q + STEP * e)
             - _frozen_plane_gradient(robot, joints, locals_, normal, q - STEP * e)) / (2 * STEP)
            for e in np.eye(robot.n)
        ]  # fmt: skip
        np.testing.assert_allclose(plane, np.column_stack(columns), atol=TOLERANCE,
                                   err_msg=model.describe_pair(pair))  # fmt: skip
        checked += 1
    return checked


def test_the_plane_hessian_is_that_of_the_witness_points_held_on_their_bodies():
    """Sphere, box and capsule obstacles beside the Panda (hull faces, edges and vertices), the
    Panda against itself (hull against hull) and a capsule arm against a sphere."""
    panda = load_robot("panda")
    q = panda.start_posture + 0.1 * np.sin(np.arange(1.0, 8.0))
    elbow, hand = joint_origin(panda, 4, q), joint_origin(panda, 7, q)
    checked = 0
    for obstacle in (
        Obstacle("sphere", tuple(elbow + np.array([0.0, 0.15, 0.05])), radius=0.05),
        Obstacle("box", tuple(elbow + np.array([0.2, 0.0, 0.0])), size=(0.1, 0.1, 0.1)),
        Obstacle("capsule", tuple(hand + np.array([0.0, 0.12, 0.0])), radius=0.03, length=0.2),
    ):
        model = CollisionModel(panda, (obstacle,))
        checked += _check_plane(panda, model, model.obstacle_pairs, q, 0.15)
    model = CollisionModel(panda)
    checked += _check_plane(panda, model, model.self_pairs, q, 0.15)
    arm = random_arm(1, 7)
    beside = joint_origin(arm, 3, arm.start_posture) + np.array([0.0, 0.0, 0.12])
    model = CollisionModel(arm, (Obstacle("sphere", tuple(beside), radius=0.04),))
    checked += _check_plane(arm, model, model.obstacle_pairs, arm.start_posture, 0.5)
    assert checked >= 20


def test_the_plane_hessian_moves_continuously_where_the_exact_one_jumps():
    """The Panda's elbow swept past a sphere in steps of 1e-4 rad: the exact ∇²d of the nearest
    pair jumps (its witness point crosses the hull's faces, edges and vertices) by far more than
    the witness plane's changes in any step, which stays of the order of the step."""
    panda = load_robot("panda")
    q0 = panda.start_posture + 0.1 * np.sin(np.arange(1.0, 8.0))
    centre = joint_origin(panda, 4, q0) + np.array([0.0, 0.15, 0.05])
    model = CollisionModel(panda, (Obstacle("sphere", tuple(centre), radius=0.05),))
    direction = np.zeros(panda.n)
    direction[[0, 2]] = [1.0, 0.5]
    step = 1e-4
    previous, exact_changes, plane_changes = None, [], []
    for t in np.arange(0.0, 0.2, step):
        arm, collision = _state(panda, model, q0 + t * direction)
        pair = model.nearest(arm.data, collision, model.obstacle_pairs).pair
        _, _, exact = pair_derivatives(arm, model, collision, pair)
        _, _, plane = pair_derivatives(arm, model, collision, pair, plane=True)
        if previous is not None and previous[0] == pair:
            exact_changes.append(np.linalg.norm(exact - previous[1], 2))
            plane_changes.append(np.linalg.norm(plane - previous[2], 2))
        previous = (pair, exact, plane)
    assert len(plane_changes) > 1000
    assert max(exact_changes) > 0.1  # a jump of the exact Hessian
    assert max(plane_changes) < 20 * step  # continuous: Lipschitz, of the order of the step
    assert max(plane_changes) < 1e-3 * max(exact_changes)


@pytest.mark.parametrize("kind", ["clearance", "self_collision"])
def test_the_criteria_give_j_h_the_plane_hessian_and_keep_theirs_exact(kind):
    robot = load_robot("panda")
    q0 = robot.start_posture
    if kind == "clearance":
        ball = Obstacle(
            "sphere", tuple(joint_origin(robot, 4, q0) + np.array([0.0, 0.2, 0.0])), 0.05
        )
        plane, exact = (Clearance(robot, (ball,), 0.2, q0, hessian=h) for h in ("plane", "exact"))
    else:
        plane, exact = (SelfCollision(robot, 0.05, q0, hessian=h) for h in ("plane", "exact"))
    q = q0 + np.array([0.0, 0.1, 0.0, 0.0, 0.1, -1.5, 0.0])
    kinematics = robot.task_kinematics
    arm = kinematics.arm_state(q, kinematics.model.createData())
    value, gradient, for_j_h = plane.terms_at(arm)
    assert value > 0
    assert np.linalg.norm(for_j_h - exact.hessian_at(arm)) > 1e-3  # the two differ here
    np.testing.assert_array_equal(for_j_h, plane.plane_hessian_at(arm))
    # two criteria, two coal queries (each warm-started by its own history): equal to rounding
    np.testing.assert_allclose(plane.hessian_at(arm), exact.hessian_at(arm), atol=1e-12)
    np.testing.assert_array_equal(exact.terms_at(arm)[2], exact.hessian_at(arm))
    np.testing.assert_allclose(gradient, exact.terms_at(arm)[1], atol=1e-12)
    assert plane.to_dict()["hessian"] == "plane" and exact.to_dict()["hessian"] == "exact"
    # along the null space, as the task asks inside a sum with a term that has no Hessian
    directions = np.linalg.qr(np.cos(np.outer(np.arange(1.0, 8.0), [1.0, 2.0, 3.0])))[0]
    np.testing.assert_allclose(plane.hessian_along_at(arm, directions), for_j_h @ directions)
    np.testing.assert_allclose(exact.hessian_along_at(arm, directions),
                               exact.hessian_at(arm) @ directions)  # fmt: skip
    quartic = Quartic()
    total = WeightedSum([plane, quartic], [1.0, 1.0])
    assert not total.exact_hessian  # the task then differences the quartic along N
    np.testing.assert_allclose(
        total.hessian_along_at(arm, directions),
        for_j_h @ directions + quartic.hessian_along(q, directions),
        atol=1e-6,
    )


class Quartic(RedundancyCriterion):
    """Σ q⁴/4, with no Hessian of its own."""

    def value(self, q):
        return float(np.sum(np.asarray(q) ** 4) / 4)

    def gradient(self, q):
        return np.asarray(q, dtype=float) ** 3


def test_an_unknown_hessian_is_refused_in_one_line_naming_the_criterion():
    robot = load_robot("panda")
    with pytest.raises(ConfigurationError, match="self_collision: hessian must be one of"):
        SelfCollision(robot, hessian="gauss")
    ball = Obstacle("sphere", (-0.282, 0.0, 0.42), radius=0.05)
    scenario = nnac.scenario_for("panda").with_strategy(
        "augmented", criterion=["rest_posture", {"name": "clearance", "hessian": 3}]
    )
    scenario = replace(scenario, obstacles=(ball,))
    with pytest.raises(ConfigurationError) as refused:
        scenario.prepare()
    assert "clearance: hessian must be one of 'plane', 'exact', got 3" in str(refused.value)
    assert "\n" not in str(refused.value)


def test_a_scenario_table_chooses_the_hessian():
    ball = Obstacle("sphere", (-0.282, 0.0, 0.42), radius=0.05)
    for kind in ("plane", "exact"):
        scenario = nnac.scenario_for("panda").with_strategy(
            "augmented", criterion=["rest_posture", {"name": "clearance", "hessian": kind}]
        )
        prepared = replace(scenario, obstacles=(ball,)).prepare()
        assert f'"hessian": "{kind}"' in json.dumps(prepared.task.criterion.to_dict())
