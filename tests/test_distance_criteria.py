"""The distance criteria (clearance, self_collision) and the derivatives they rest on: each pair's
∇d and ∇²d against central differences where the Hessian is claimed exact, the bound the docs give
where it is capped, the barrier's continuity, and the refusals (no obstacle, a start inside one)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import joint_origin, load_robot, random_arm

from nnac.exceptions import ConfigurationError, StartCollisionError
from nnac.model.collision import CollisionModel
from nnac.model.distance_derivatives import pair_derivatives
from nnac.model.obstacles import Obstacle
from nnac.setup.criterion_choice import criterion_for, criterion_notes
from nnac.tasks.criteria import Clearance, SelfCollision
from nnac.tasks.criteria.distance_barrier import INNER, RAMP, RISE

STEP = 1e-6
#: |exact − difference| allowed on ∇d and ∇²d (the largest seen is 1e-9; a wrong term is O(0.1)).
TOLERANCE = 1e-7


def _derivatives_at(robot, model: CollisionModel, pairs, q, within: float):
    """{pair: (d, ∇d, ∇²d)} for the pairs within ``within`` at q, from a pass of their own."""
    kinematics = robot.task_kinematics
    arm = kinematics.arm_state(q, kinematics.model.createData())
    collision = model.data()
    model.place(arm.data, collision)
    found = {}
    for pair in pairs:
        distance, gradient, hessian = pair_derivatives(arm, model, collision, pair)
        if distance < within:
            found[pair] = (distance, gradient, hessian)
    return found


def _check_against_differences(robot, model, pairs, q, within=0.15) -> int:
    """Assert ∇d and ∇²d of every pair within ``within`` at q against central differences of d
    and of ∇d; returns how many pairs were checked."""
    base = _derivatives_at(robot, model, pairs, q, within)
    n = robot.n
    checked = 0
    for pair, (distance, gradient, hessian) in base.items():
        if distance <= 1e-3:
            continue  # overlapping (or touching): the Hessian is not claimed exact there
        plus = [_derivatives_at(robot, model, [pair], q + STEP * e, 1.0)[pair] for e in np.eye(n)]
        minus = [_derivatives_at(robot, model, [pair], q - STEP * e, 1.0)[pair] for e in np.eye(n)]
        slope = np.array([(p[0] - m[0]) / (2 * STEP) for p, m in zip(plus, minus)])
        curvature = np.column_stack([(p[1] - m[1]) / (2 * STEP) for p, m in zip(plus, minus)])
        label = model.describe_pair(pair)
        np.testing.assert_allclose(gradient, slope, atol=TOLERANCE, err_msg=label)
        np.testing.assert_allclose(hessian, curvature, atol=TOLERANCE, err_msg=label)
        checked += 1
    return checked


def test_pair_hessians_match_differences_for_every_feature_pair():
    """A sphere, a box and a capsule obstacle beside the Panda's links and fingers (hull vertices,
    edges and faces, box faces and edges, a capsule's side and ends), the Panda against itself
    (hull against hull) and a capsule arm against a sphere and itself."""
    panda = load_robot("panda")
    q = panda.start_posture + 0.1 * np.sin(np.arange(1.0, 8.0))
    elbow, hand = joint_origin(panda, 4, q), joint_origin(panda, 7, q)
    scenes = [
        Obstacle("sphere", tuple(elbow + np.array([0.0, 0.15, 0.05])), radius=0.05),
        Obstacle("box", tuple(elbow + np.array([0.2, 0.0, 0.0])), size=(0.1, 0.1, 0.1)),
        Obstacle("capsule", tuple(hand + np.array([0.0, 0.12, 0.0])), radius=0.03, length=0.2),
        Obstacle("sphere", tuple(hand + np.array([0.06, 0.06, -0.1])), radius=0.02),
    ]
    checked = 0
    for obstacle in scenes:
        model = CollisionModel(panda, (obstacle,))
        checked += _check_against_differences(panda, model, model.obstacle_pairs, q)
    model = CollisionModel(panda)
    checked += _check_against_differences(panda, model, model.self_pairs, q)
    arm = random_arm(1, 7)
    q7 = arm.start_posture
    beside = joint_origin(arm, 3, q7) + np.array([0.0, 0.0, 0.12])
    model = CollisionModel(arm, (Obstacle("sphere", tuple(beside), radius=0.04),))
    checked += _check_against_differences(arm, model, model.obstacle_pairs, q7)
    model = CollisionModel(arm)
    checked += _check_against_differences(arm, model, model.self_pairs, q7, within=0.5)
    assert checked >= 40


def test_the_capped_curvature_differs_by_at_most_what_the_docs_say():
    """Where ρ is below the floor, the 1/ρ term Jᵀ(I − nnᵀ − EA⁺Eᵀ)J / ρ divides by the floor
    instead: ∇²d moves by at most ‖J‖²(1/ρ − 1/floor), J the core's Jacobian (an obstacle's is
    zero; a box's core is its witness point), and it does move where the features curve."""
    panda = load_robot("panda")
    q = panda.start_posture + 0.1 * np.sin(np.arange(1.0, 8.0))
    hand = joint_origin(panda, 7, q)
    kinematics = panda.task_kinematics
    arm = kinematics.arm_state(q, kinematics.model.createData())
    moved = 0
    for offset in ([0.08, 0.08, -0.15], [-0.08, 0.08, -0.2], [0.1, -0.05, -0.1]):
        model = CollisionModel(panda, (Obstacle("sphere", tuple(hand + offset), radius=0.01),))
        collision = model.data()
        model.place(arm.data, collision)
        for pair in model.obstacle_pairs:
            contact = model.contact(collision, pair)
            if not 1e-3 < contact.distance < 0.1:
                continue
            rho = contact.distance + 0.01  # the sphere's core is its centre
            floor = 2.0 * rho
            _, _, exact = pair_derivatives(arm, model, collision, pair)
            _, _, capped = pair_derivatives(arm, model, collision, pair, floor=floor)
            joint = int(model.joints[contact.shapes[0]])
            core_jacobian = np.linalg.norm(arm.point_jacobian(joint, contact.first), 2)
            change = np.linalg.norm(capped - exact, 2)
            assert change <= core_jacobian**2 * (1 / rho - 1 / floor) + 1e-12
            moved += change > 1e-6
    assert moved >= 1


def test_the_barrier_is_twice_continuously_differentiable_and_bounded():
    robot = load_robot("panda")
    elbow = joint_origin(robot, 4, robot.start_posture)
    criterion = Clearance(
        robot, (Obstacle("sphere", tuple(elbow + np.array([0.0, 0.4, 0.0])), 0.05),)
    )
    s = criterion.safety
    outer = criterion.stiffness / criterion.length**2
    inner = INNER * outer
    steepest = max(outer / (RAMP * s), (inner - outer) / (RISE * s))  # max |φ‴|
    for d in np.concatenate([np.linspace(-0.05, 0.15, 41), [s, s / 2, 0.3 * s, 0.0]]):
        _, slope, curvature = criterion.barrier(d)
        h = 1e-6
        up, down = criterion.barrier(d + h), criterion.barrier(d - h)
        assert slope == pytest.approx((up[0] - down[0]) / (2 * h), abs=1e-6)
        # a central difference of φ' is off by at most h·max|φ‴|
        assert curvature == pytest.approx((up[1] - down[1]) / (2 * h), abs=h * steepest)
        assert 0.0 <= curvature <= inner + 1e-9  # bounded, inside the obstacle too
        assert abs(up[2] - down[2]) < 1e-3 * inner  # φ'' continuous (C²)
    assert criterion.barrier(s) == (0.0, 0.0, 0.0)
    assert criterion.barrier(s + 0.01) == (0.0, 0.0, 0.0)


def test_the_barrier_curvature_rises_to_its_inner_value_and_its_integrals_start_at_the_safety():
    """The documented profile: φ'' from 0 at d = s to C at s/2, on to C_in = 6C at 0.3·s, flat
    past contact; φ' and φ its integrals from zero at d = s (trapezoids, independent of the
    closed forms)."""
    robot = load_robot("ur5")
    start = robot.start_posture
    centre = joint_origin(robot, 3, start) + np.array([0.0, 0.5, 0.0])
    criterion = Clearance(robot, (Obstacle("sphere", tuple(centre), 0.05),))
    s = criterion.safety
    outer = criterion.stiffness / criterion.length**2
    curvature = {d: criterion.barrier(d)[2] for d in (s, 0.75 * s, s / 2, 0.4 * s, 0.3 * s, -s)}
    assert curvature[s] == 0.0
    assert curvature[0.75 * s] == pytest.approx(outer / 2)
    assert curvature[s / 2] == pytest.approx(outer)
    assert curvature[0.4 * s] == pytest.approx(3.5 * outer)
    assert curvature[0.3 * s] == pytest.approx(6.0 * outer)
    assert curvature[-s] == pytest.approx(6.0 * outer)
    distances = np.linspace(s, -0.02, 60001)  # from the safety inward
    step = distances[0] - distances[1]
    terms = np.array([criterion.barrier(d) for d in distances])
    push = np.concatenate([[0.0], np.cumsum(0.5 * (terms[1:, 2] + terms[:-1, 2]) * step)])
    assert -terms[:, 1] == pytest.approx(push, abs=1e-6 * outer)
    value = np.concatenate([[0.0], np.cumsum(0.5 * (push[1:] + push[:-1]) * step)])
    assert terms[:, 0] == pytest.approx(value, abs=1e-8 * outer)


def test_the_criteria_agree_with_differences_of_their_own_value():
    """Ω, ∇Ω and ∇²Ω of clearance and self_collision at postures where pairs are within s."""
    robot = load_robot("panda")
    q0 = robot.start_posture
    elbow = joint_origin(robot, 4, q0)
    for criterion in (
        Clearance(
            robot, (Obstacle("sphere", tuple(elbow + np.array([0.0, 0.2, 0.0])), 0.05),), 0.2, q0
        ),
        SelfCollision(robot, 0.05, q0),
    ):
        postures = (
            q0 + 0.05 * np.cos(np.arange(7.0)),
            q0 + np.array([0.0, 0.1, 0.0, 0.0, 0.1, -1.5, 0.0]),
        )
        assert max(criterion.value(q) for q in postures) > 0  # the barrier acts there
        for q in postures:
            gradient, hessian = criterion.gradient(q), criterion.hessian(q)
            steps = np.eye(7) * STEP
            slope = [(criterion.value(q + e) - criterion.value(q - e)) / (2 * STEP) for e in steps]
            curve = [(criterion.gradient(q + e) - criterion.gradient(q - e)) / (2 * STEP)
                     for e in steps]  # fmt: skip
            np.testing.assert_allclose(gradient, slope, atol=1e-6)
            np.testing.assert_allclose(hessian, np.column_stack(curve), atol=1e-5)
        assert criterion.values(np.array([q0, q])).tolist() == pytest.approx(
            [criterion.value(q0), criterion.value(q)]
        )


def test_clearance_without_obstacles_says_how_to_give_them():
    robot = load_robot("panda")
    with pytest.raises(ConfigurationError) as caught:
        criterion_for({"criterion": "rest_posture+clearance"}, True, robot, robot.start_posture)
    text = str(caught.value)
    assert "[[obstacles]]" in text and "--obstacle" in text and "\n" not in text


def test_a_start_inside_an_obstacle_is_refused_before_the_run():
    robot = load_robot("panda")
    q0 = robot.start_posture
    elbow = joint_origin(robot, 4, q0)
    ball = Obstacle("sphere", tuple(elbow), radius=0.04, name="obstacle 1")
    with pytest.raises(StartCollisionError) as caught:
        criterion_for({"criterion": "rest_posture+clearance"}, True, robot, q0, (ball,))
    assert caught.value.obstacle == "obstacle 1" and caught.value.distance < 0
    assert "panda_link" in str(caught.value)


def test_built_in_parameters_and_notes():
    arm = load_robot("planar3r")
    ball = Obstacle("sphere", (0.7, 0.0, 0.9), radius=0.1)
    spec = {"criterion": ["rest_posture", {"name": "clearance", "safety": 0.05}]}
    criterion = criterion_for(spec, False, arm, arm.start_posture, (ball,))
    notes = criterion_notes(criterion)
    assert any("capsules" in note for note in notes)  # planar3r has no collision geometry
    clearance = criterion.terms[1]
    assert clearance.safety == 0.05 and clearance.to_dict()["kind"] == "clearance"
    for bad in (-1.0, 10**400):  # an int beyond any float is refused in the same line
        with pytest.raises(ConfigurationError, match="safety must be a distance"):
            criterion_for({"criterion": {"name": "clearance", "safety": bad}}, False, arm,
                          arm.start_posture, (ball,))  # fmt: skip
    with pytest.raises(ConfigurationError, match="takes no parameter"):
        criterion_for({"criterion": {"name": "clearance", "margin": 1.0}}, False, arm,
                      arm.start_posture, (ball,))  # fmt: skip


def test_a_table_sets_the_inner_curvature_and_a_bad_one_is_refused():
    """``inner`` = 1 is the barrier before its rise: flat at C from s/2 on; the default rises to
    6C; the table's value reaches both barriers and their descriptions."""
    arm = load_robot("planar3r")
    ball = Obstacle("sphere", (0.7, 0.0, 0.9), radius=0.1)
    for name in ("clearance", "self_collision"):
        flat = criterion_for({"criterion": {"name": name, "inner": 1}}, False, arm,
                             arm.start_posture, (ball,))  # fmt: skip
        default = criterion_for({"criterion": name}, False, arm, arm.start_posture, (ball,))
        outer = flat.stiffness / flat.length**2
        s = flat.safety
        assert flat.barrier(0.3 * s)[2] == pytest.approx(outer)
        assert flat.barrier(-s)[2] == pytest.approx(outer)
        assert default.barrier(0.3 * s)[2] == pytest.approx(6.0 * outer)
        assert flat.barrier(0.6 * s) == default.barrier(0.6 * s)  # the same outside s/2
        assert flat.to_dict()["inner"] == 1.0 and default.to_dict()["inner"] == 6.0
        for bad in (0.5, float("nan"), "8", True, 10**400):  # an int beyond any float too
            with pytest.raises(ConfigurationError, match=f"{name}.*inner must be a number ≥ 1"):
                criterion_for({"criterion": {"name": name, "inner": bad}}, False, arm,
                              arm.start_posture, (ball,))  # fmt: skip


def test_self_collision_leaves_out_adjacent_links_and_pairs_close_at_the_start():
    robot = load_robot("panda")
    criterion = SelfCollision(robot, 0.1, robot.start_posture)
    model = criterion.collision
    parents = list(model.model.parents)
    for pair in criterion.pairs:
        a, b = (int(model.joints[s]) for s in model.pair_shapes[pair])
        assert a != b and parents[a] != b and parents[b] != a
    data = robot.task_kinematics.model.createData()
    pin.forwardKinematics(robot.task_kinematics.model, data, robot.start_posture)
    near = model.contacts(data, model.data(), criterion.pairs, 0.1)
    assert near == []  # every pair kept is clear of s at the start
    assert criterion.left_out and any("left out" in note for note in criterion.notes)
    assert criterion.value(robot.start_posture) == 0.0


def test_the_run_notes_say_the_arm_is_made_of_capsules():
    """planar3r's URDF has no collision geometry: a run that keeps it clear says how it is shaped."""
    from dataclasses import replace

    from nnac.setup.scenario import default_scenario

    ball = Obstacle("sphere", (0.6, 0.0, 1.1), radius=0.05, name="obstacle 1")
    scenario = replace(default_scenario(), obstacles=(ball,), duration=0.2, gain_mode="auto",
                       strategy={"kind": "augmented", "criterion": "rest_posture+clearance"})  # fmt: skip
    prepared = scenario.prepare()
    assert any("no collision geometry" in note and "capsules" in note for note in prepared.notes)


def test_the_augmented_task_logs_the_criterion_it_was_given_in_one_call():
    """Ω, ∇Ω and ∇²Ω come from one terms_at call a step; the log's Ω is the criterion's value."""
    from nnac.tasks.augmented import AugmentedTask
    from nnac.tasks.cartesian import CartesianTask
    from nnac.trajectories import MinimumJerkLine

    robot = load_robot("panda")
    q0 = robot.start_posture
    elbow = joint_origin(robot, 4, q0)
    ball = Obstacle("sphere", tuple(elbow + np.array([0.0, 0.2, 0.0])), radius=0.05)
    criterion = criterion_for({"criterion": "rest_posture+clearance"}, True, robot, q0, (ball,))
    start = robot.position(q0)
    task = AugmentedTask(CartesianTask(robot, MinimumJerkLine(start, start, 1.0)), criterion)
    task.reset(q0)
    for q in (q0, q0 + 0.05 * np.sin(np.arange(1.0, 8.0))):
        task.measure(q)
        assert criterion.value(q) > 0 and task.log_vector[-1] == pytest.approx(criterion.value(q))


@pytest.mark.parametrize(
    "bad",
    [0.0, -2.0, float("inf"), float("nan"), "50", True, None, pytest.param(10**400, id="huge")],
)
def test_a_bad_stiffness_from_python_is_refused_in_one_line(bad):
    # The Python API is the one door that takes κ (Clearance and SelfCollision's ``stiffness``).
    arm = load_robot("planar3r")
    ball = Obstacle("sphere", (0.7, 0.0, 0.9), radius=0.1)
    with pytest.raises(
        ConfigurationError, match=r"clearance.*stiffness must be a number > 0"
    ) as caught:
        Clearance(arm, (ball,), stiffness=bad)
    assert "\n" not in str(caught.value)
    with pytest.raises(ConfigurationError, match=r"self_collision.*stiffness must be a number > 0"):
        SelfCollision(load_robot("panda"), stiffness=bad)
