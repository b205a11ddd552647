"""The controller cannot reach the model: a prepared run's task, controller and loop hold the arm's
kinematics only, while its plant holds the ground truth.

The check walks the object graph (``gc.get_referents``, and function closures) from each object and
looks for a :class:`GroundTruth`, a :class:`Robot` (which holds one), a Pinocchio model with mass, or
one of the ground truth's own Pinocchio data.
"""

from __future__ import annotations

import gc
import types

import numpy as np
import pinocchio as pin
import pytest

from nnac.model.ground_truth import GroundTruth
from nnac.model.robot import Robot
from nnac.model.task_kinematics import TaskKinematics
from nnac.setup.presets import scenario_for

#: The most objects a walk visits; a walk that needs more fails rather than pass unfinished.
LIMIT = 200_000


def _referents(thing) -> list:
    if isinstance(thing, types.FunctionType):  # its closure and defaults, not its module's globals
        cells = [cell.cell_contents for cell in thing.__closure__ or ()]
        return cells + list(thing.__defaults__ or ()) + list((thing.__kwdefaults__ or {}).values())
    return gc.get_referents(thing)


def reachable(*roots) -> list:
    """Every object reachable from ``roots``, modules, classes and arrays' buffers left out."""
    seen, order, stack = set(), [], list(roots)
    while stack:
        thing = stack.pop()
        if id(thing) in seen or isinstance(thing, (types.ModuleType, type)):
            continue
        seen.add(id(thing))
        order.append(thing)
        assert len(order) < LIMIT, "the walk did not finish"
        if isinstance(thing, (np.ndarray, str, bytes, int, float)):
            continue
        if type(thing).__module__.startswith("numba"):  # compiled kernels: their own world
            continue
        stack.extend(_referents(thing))
    return order


def model_leaks(objects, truth: GroundTruth) -> list[str]:
    """What of the dynamics ``objects`` hold: GroundTruth or Robot instances, a Pinocchio model
    with mass, or one of ``truth``'s Pinocchio data."""
    own_data = {id(truth.data), id(truth._gravity_data)}
    found = []
    for thing in objects:
        if isinstance(thing, (GroundTruth, Robot)):
            found.append(repr(thing))
        elif isinstance(thing, pin.Model) and any(i.mass > 0 for i in thing.inertias):
            found.append("a pin.Model with mass")
        elif isinstance(thing, pin.Data) and id(thing) in own_data:
            found.append("the ground truth's pin.Data")
    return found


@pytest.fixture(scope="module", params=[("planar3r", "cartesian"), ("planar3r", "augmented"),
                                        ("panda", "augmented")], ids=lambda p: "-".join(p))  # fmt: skip
def prepared(request):
    robot, strategy = request.param
    scenario = scenario_for(robot).with_strategy(strategy)
    return scenario.prepare()


def test_the_task_controller_and_loop_hold_no_reference_to_the_dynamics(prepared):
    loop = prepared.loop()
    loop.reset(prepared.q0, dynamics=prepared.robot.ground_truth)
    loop.step(prepared.q0, np.zeros(prepared.robot.n))
    objects = reachable(prepared.task, prepared.controller, loop)
    assert model_leaks(objects, prepared.robot.ground_truth) == []
    # what they do hold: the kinematics, on a massless copy of the model
    assert any(isinstance(thing, TaskKinematics) for thing in objects)
    models = [thing for thing in objects if isinstance(thing, pin.Model)]
    assert models and all(i.mass == 0 for model in models for i in model.inertias)


def test_the_plant_holds_the_ground_truth(prepared):
    plant = prepared.plant()
    assert isinstance(plant.dynamics, GroundTruth)
    leaks = model_leaks(reachable(plant), prepared.robot.ground_truth)
    assert "a pin.Model with mass" in leaks and repr(prepared.robot.ground_truth) in leaks


def test_the_kinematic_half_cannot_compute_the_mass_matrix(prepared):
    kinematics = prepared.task.robot
    q = prepared.q0
    assert not np.any(pin.crba(kinematics.model, kinematics.data, q))
    assert not np.any(pin.computeGeneralizedGravity(kinematics.model, kinematics.data, q))
    # while its kinematics are the full model's, bit for bit
    robot = prepared.robot
    data = robot.model.createData()
    frame = robot.tool_frame_id
    expected = pin.computeFrameJacobian(robot.model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)
    got = pin.computeFrameJacobian(kinematics.model, kinematics.data, q, frame,
                                   pin.LOCAL_WORLD_ALIGNED)  # fmt: skip
    assert np.array_equal(expected, got)


def test_the_walk_finds_a_robot_given_to_a_task_by_hand(prepared):
    """The check itself can fail: a task that kept the whole robot is caught."""
    task = prepared.task
    kept = task.robot
    try:
        task.robot = prepared.robot  # what the task would hold without the separation
        leaks = model_leaks(reachable(task), prepared.robot.ground_truth)
    finally:
        task.robot = kept
    assert leaks
