"""The manipulability criterion, Ω = −log w with Yoshikawa's w = √det(J_p J_pᵀ)
(nnac.tasks.criteria.Manipulability), the ``manipulability`` built-in, and the run's mean w.

* Ω against w computed here from Pinocchio's frame Jacobian (its position rows, numpy's det, and
  the product of the singular values), at postures of the Panda (its position, pose and axis
  tasks), the UR5, the planar arm (axes xz), a random 7-joint arm and a chain with a prismatic joint.
* ∇Ω and ∇²Ω (the compiled kernel's, exact) against central differences of Ω and of ∇Ω, and the
  kernel against the plain numpy reference (:meth:`Manipulability.reference_terms`).
  Tolerance: a central difference with step 1e-6 is off by ~1e-10 here (rounding of Ω ≈ 3 over
  the step); asserted 1e-7·max(1, |·|), far below any dropped or mis-signed term (each of the
  Hessian's three terms is of order 0.1–1 at these postures).
* The mean manipulability of a run's summary against w computed here from its logged q.
"""

from __future__ import annotations

import functools
import json
from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest
from conftest import load_robot, random_arm

from nnac import ConfigurationError, Manipulability, Robot, SingularConfigurationError
from nnac.model.manipulability import manipulability
from nnac.setup.criterion_choice import criterion_for
from nnac.setup.presets import scenario_for
from nnac.setup.scenario import default_scenario
from nnac.sim.log import SimulationLog
from nnac.tasks.augmented import AugmentedTask
from nnac.tasks.cartesian import CartesianTask
from nnac.tasks.criteria import LimitGuard, RestPosture, WeightedSum, from_dict
from nnac.trajectories import MinimumJerkLine

STEP = 1e-6
TOLERANCE = 1e-7
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

_LINK = ('<link name="{0}"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" '
         'ixy="0" ixz="0" iyz="0"/></inertial></link>')  # fmt: skip
_JOINT = ('<joint name="{0}" type="{1}"><parent link="{2}"/><child link="{3}"/>'
          '<origin xyz="{4}"/><axis xyz="{5}"/>'
          '<limit lower="-1.5" upper="1.5" effort="100" velocity="1"/></joint>')  # fmt: skip


@functools.cache
def prismatic_chain() -> Robot:
    """Five joints, the second prismatic (along x), task xyz: a redundant chain whose axes and
    offsets leave no joint that does not move the tool."""
    import atexit
    import shutil
    import tempfile
    from pathlib import Path

    folder = Path(tempfile.mkdtemp(prefix="nnac-prismatic-"))
    atexit.register(shutil.rmtree, folder, ignore_errors=True)
    parts = [_LINK.format(name) for name in ("base", "l1", "l2", "l3", "l4", "l5", "tool")]
    parts += [
        _JOINT.format("j1", "revolute", "base", "l1", "0 0 0.1", "0 0 1"),
        _JOINT.format("j2", "prismatic", "l1", "l2", "0.2 0 0", "1 0 0"),
        _JOINT.format("j3", "revolute", "l2", "l3", "0 0 0.1", "0 1 0"),
        _JOINT.format("j4", "revolute", "l3", "l4", "0.15 0 0", "1 0 0"),
        _JOINT.format("j5", "revolute", "l4", "l5", "0 0.1 0", "0 1 0"),
        '<joint name="t" type="fixed"><parent link="l5"/><child link="tool"/>'
        '<origin xyz="0.1 0.03 0.05"/></joint>',
    ]
    urdf = folder / "rprrr.urdf"
    urdf.write_text(f'<robot name="rprrr">{"".join(parts)}</robot>', encoding="utf-8")
    return Robot(urdf, tool_frame="tool", axes="xyz", start_posture=[0.3, 0.2, -0.4, 0.5, 0.6])


@functools.cache
def arm(name: str) -> Robot:
    if name == "random":
        return random_arm(2, 7)
    if name == "prismatic":
        return prismatic_chain()
    if name in ("panda-pose", "panda-axis"):
        return Robot.load("panda", orientation={"pose": "full", "axis": "axis"}[name[6:]])
    return load_robot(name)


ARMS = ("panda", "ur5", "planar3r", "random", "prismatic")


def postures(robot: Robot, count: int = 3) -> list[np.ndarray]:
    """Postures about the start (fixed offsets, no random draw), inside the limits."""
    rng = np.random.default_rng(7)
    low, high = robot.lower_limits + 0.05, robot.upper_limits - 0.05
    return [np.clip(robot.start_posture + 0.25 * rng.normal(size=robot.n), low, high)
            for _ in range(count)]  # fmt: skip


def independent_w(robot: Robot, q: np.ndarray) -> tuple[float, float]:
    """w from Pinocchio's frame Jacobian of the robot's own model (not the task's kinematics),
    by numpy's det of J_p J_pᵀ and by the product of J_p's singular values."""
    model = robot.model
    data = model.createData()
    frame = model.getFrameId(robot.tool_frame)
    jacobian = pin.computeFrameJacobian(model, data, q, frame, _LWA).reshape(6, robot.n)
    position = jacobian[["xyz".index(axis) for axis in robot.axes]]
    by_det = float(np.sqrt(np.linalg.det(position @ position.T)))
    return by_det, float(np.prod(np.linalg.svd(position, compute_uv=False)))


def _central(function, q: np.ndarray) -> np.ndarray:
    columns = []
    for k in range(q.size):
        step = np.zeros_like(q)
        step[k] = STEP
        columns.append(
            (np.asarray(function(q + step)) - np.asarray(function(q - step))) / (2 * STEP)
        )
    return np.stack(columns, axis=-1)


def _close(exact, expected, what: str) -> None:
    error = np.abs(np.asarray(exact) - np.asarray(expected)).max()
    bound = TOLERANCE * max(1.0, float(np.abs(expected).max()))
    assert error <= bound, f"{what}: off by {error:.3g} > {bound:.3g}"


@pytest.mark.parametrize("name", [*ARMS, "panda-pose", "panda-axis"])
def test_the_value_is_minus_the_log_of_yoshikawas_index(name):
    robot = arm(name)
    criterion = Manipulability(robot.task_kinematics)
    qs = postures(robot)
    for q in qs:
        by_det, by_svd = independent_w(robot, q)
        assert by_det == pytest.approx(by_svd, rel=1e-10)
        assert criterion.value(q) == pytest.approx(-np.log(by_det), rel=1e-12, abs=1e-12)
    w = manipulability(robot.task_kinematics, np.array(qs))
    np.testing.assert_allclose(w, [independent_w(robot, q)[1] for q in qs], rtol=1e-12)
    np.testing.assert_allclose(criterion.values(np.array(qs)), -np.log(w), rtol=1e-12, atol=1e-12)
    assert criterion.to_dict() == {"kind": "manipulability"}
    assert criterion.exact_hessian and criterion.reads_arm


@pytest.mark.parametrize("name", ARMS)
def test_gradient_and_hessian_match_central_differences(name):
    robot = arm(name)
    criterion = Manipulability(robot.task_kinematics)
    for q in postures(robot):
        _close(criterion.gradient(q), _central(criterion.value, q), f"{name}: ∇Ω")
        hessian = criterion.hessian(q)
        _close(hessian, _central(criterion.gradient, q), f"{name}: ∇²Ω")
        np.testing.assert_array_equal(hessian, hessian.T)


@pytest.mark.parametrize("name", [*ARMS, "panda-pose"])
def test_the_compiled_kernel_is_the_numpy_reference(name):
    """The kernel (its own ∂J/∂q from the chain's rule) against the reference (Pinocchio's
    ∂J/∂q, point_second_derivatives and numpy's einsum), to rounding."""
    robot = arm(name)
    criterion = Manipulability(robot.task_kinematics)
    for q in postures(robot):
        state = criterion.state(q)
        value, gradient, hessian = criterion.reference_terms(state)
        assert criterion.value_at(state) == pytest.approx(value, rel=1e-13, abs=1e-13)
        np.testing.assert_allclose(criterion.gradient_at(state), gradient, rtol=0, atol=1e-12)
        np.testing.assert_allclose(criterion.hessian_at(state), hessian, rtol=0, atol=1e-12)


def test_each_state_is_computed_once_and_its_arrays_are_the_callers():
    robot = arm("panda")
    criterion = Manipulability(robot.task_kinematics)
    q = postures(robot)[0]
    state = criterion.state(q)
    first = criterion.hessian_at(state)
    expected = first.copy()
    first += 1.0
    gradient = criterion.gradient_at(state)
    kept = gradient.copy()
    gradient += 1.0
    np.testing.assert_array_equal(criterion.hessian_at(state), expected)
    np.testing.assert_array_equal(criterion.gradient_at(state), kept)
    other = criterion.state(postures(robot)[1])  # another state is computed anew
    assert not np.allclose(criterion.hessian_at(other), expected)


def test_a_singular_position_jacobian_gives_infinity_and_nan():
    """The planar arm stretched (q₂ = q₃ = 0): J_p has rank 1, w = 0."""
    robot = load_robot("planar3r")
    criterion = Manipulability(robot.task_kinematics)
    q = np.array([0.3, 0.0, 0.0])
    assert criterion.value(q) == np.inf
    assert np.all(np.isnan(criterion.gradient(q))) and np.all(np.isnan(criterion.hessian(q)))
    with pytest.raises(ConfigurationError, match=r"Manipulability: gradient is not finite"):
        criterion.check(q)
    assert criterion.values(np.array([q]))[0] > 30  # −log of σ₁σ₂ with σ₂ at rounding level


def test_the_augmented_task_refuses_a_criterion_blind_to_a_self_motion():
    """The Panda's tool is on its flange's axis: joint 7 turns it about itself, w does not change,
    J_h N is singular; the task names the joint. With a rest posture it is regular."""
    robot = load_robot("panda")
    q0 = robot.start_posture
    start = robot.position(q0)
    cartesian = CartesianTask(robot, MinimumJerkLine(start, start, 1.0))
    with pytest.raises(SingularConfigurationError, match=r"moves joint 'panda_joint7' most"):
        AugmentedTask(cartesian, Manipulability(robot.task_kinematics)).reset(q0)
    with pytest.raises(SingularConfigurationError, match=r"of LimitGuard\(Manipulability\)"):
        guarded = LimitGuard(Manipulability(robot.task_kinematics), robot.lower_limits,
                             robot.upper_limits, q0, 0.1)  # fmt: skip
        AugmentedTask(cartesian, guarded).reset(q0)
    held = WeightedSum([Manipulability(robot.task_kinematics), RestPosture(q0)], [1.0, 1.0])
    AugmentedTask(cartesian, held).reset(q0)


def test_the_built_in_adds_the_rest_posture_with_its_weight():
    robot = load_robot("panda")
    q0 = robot.start_posture
    strategy = {"criterion": "manipulability"}
    built = criterion_for(strategy, True, robot, q0)
    assert isinstance(built, LimitGuard) and isinstance(built.base, WeightedSum)
    alone, posture = built.base.terms
    assert isinstance(alone, Manipulability) and isinstance(posture, RestPosture)
    assert list(built.base.term_weights) == [1.0, 1.0]
    rest = criterion_for({"criterion": "rest_posture"}, True, robot, q0).base
    np.testing.assert_array_equal(posture.weights, rest.weights)
    np.testing.assert_array_equal(posture.rest, q0)
    light = {"criterion": {"name": "manipulability", "posture_weight": 0.25, "rest": [0.1] * 7}}
    base = criterion_for(light, True, robot, q0).base
    assert list(base.term_weights) == [1.0, 0.25]
    np.testing.assert_array_equal(base.terms[1].rest, [0.1] * 7)
    pure = criterion_for({"criterion": {"name": "manipulability", "posture_weight": 0}}, False,
                         robot, q0)  # fmt: skip
    assert type(pure) is Manipulability
    for bad in (-1.0, "heavy", float("nan"), True):
        spec = {"criterion": {"name": "manipulability", "posture_weight": bad}}
        with pytest.raises(ConfigurationError, match=r"posture_weight must be a number ≥ 0"):
            criterion_for(spec, True, robot, q0)


def test_a_description_does_not_rebuild_it_without_the_arm():
    with pytest.raises(ConfigurationError, match=r"'manipulability' reads the arm's kinematics"):
        from_dict({"kind": "manipulability"})
    robot = load_robot("panda")
    summed = WeightedSum([Manipulability(robot.task_kinematics), RestPosture(robot.start_posture)])
    with pytest.raises(ConfigurationError, match=r"Manipulability\(robot.task_kinematics\)"):
        from_dict(summed.to_dict())


def _w_by_hand(robot: Robot, qs: np.ndarray) -> np.ndarray:
    return np.array([independent_w(robot, q)[0] for q in qs])


@pytest.mark.parametrize("kind", ["cartesian", "augmented"])
def test_the_summary_has_the_mean_manipulability_of_the_logged_postures(kind, tmp_path):
    scenario = replace(default_scenario(), duration=0.3).with_strategy(kind)
    log = scenario.run()
    robot = scenario.robot()
    expected = _w_by_hand(robot, log.q).mean()
    assert log.summary()["mean_manipulability"] == pytest.approx(expected, rel=1e-12)
    assert abs(expected - _w_by_hand(robot, log.q[:1])[0]) > 1e-6  # the arm moved: not q0's w
    _, saved = log.save(tmp_path / "run")
    summary = json.loads(saved.read_text())["summary"]
    assert summary["mean_manipulability"] == pytest.approx(expected, rel=1e-12)
    loaded = SimulationLog.load(saved)
    assert loaded.summary()["mean_manipulability"] == summary["mean_manipulability"]


def test_a_short_panda_run_with_the_built_in_logs_its_omega():
    """The task's Ω (from the states of its own passes, the compiled kernel's Cholesky) is the
    criterion's along the logged q (a pass and singular values of its own, per row)."""
    scenario = replace(scenario_for("panda"), duration=0.2)
    log = scenario.with_strategy("augmented", criterion="manipulability").run()
    assert log.status == "complete"
    criterion = criterion_for({"criterion": "manipulability"}, True, scenario.robot(), log.q[0])
    np.testing.assert_allclose(log.omega, criterion.values(log.q), rtol=1e-10)
    w = _w_by_hand(scenario.robot(), log.q)
    assert log.summary()["mean_manipulability"] == pytest.approx(w.mean(), rel=1e-12)
