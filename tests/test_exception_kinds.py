"""Each kind of refusal raises a class of its own, carrying its figures, under NnacError.

The figures are checked against values found without the library's code: the URDF's own numbers
(read with ElementTree), an SVD of a Jacobian written out from the URDF's link lengths, a gravity
torque from a finite difference of the potential energy, a workspace sampled on a grid.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from conftest import weak_random_arm
from test_zero_tuning import potential_energy_gravity

from nnac import (
    AugmentedTask,
    CartesianTask,
    ClosedLoop,
    ConfigurationError,
    EffortLimitError,
    JointDisplacement,
    JointLimitError,
    NeuralAdaptiveController,
    NnacError,
    NotResetError,
    PathOutOfReachError,
    Robot,
    SingularConfigurationError,
    TrajectoryError,
    WeightsMismatchError,
)
from nnac.setup.presets import scenario_for
from nnac.setup.scenario import default_scenario
from nnac.trajectories import Circle

PLANAR = Path(__file__).resolve().parents[1] / "robots" / "planar3r.urdf"


def _urdf_joints(path: Path) -> dict[str, ET.Element]:
    return {joint.get("name"): joint for joint in ET.parse(path).getroot().iter("joint")}


def _lengths(path: Path) -> np.ndarray:
    """The planar arm's link lengths [m]: the x offsets of joint2, joint3 and the tool joint."""
    offsets = [float(j.find("origin").get("xyz").split()[0]) for j in _urdf_joints(path).values()]
    return np.array(offsets[1:])  # joint1 sits at the base


def _planar_jacobian(lengths: np.ndarray, q: np.ndarray) -> np.ndarray:
    """∂(x, z)/∂q [m/rad], (2, n), for n joints about −y that turn +x toward +z."""
    phi = np.cumsum(q)
    return np.array(
        [
            [-np.sum(lengths[k:] * np.sin(phi[k:])) for k in range(len(q))],
            [np.sum(lengths[k:] * np.cos(phi[k:])) for k in range(len(q))],
        ]
    )


def _planar_scenario(urdf: Path, q0, **changes):
    return replace(
        scenario_for(str(urdf)), tool_frame="tool", axes="xz", q0=np.array(q0), **changes
    )


# ------------------------------------------------------------------ NotResetError


def test_a_loop_or_controller_used_before_reset_says_what_was_called(planar3r):
    loop = ClosedLoop(CartesianTask(planar3r, Circle([0.9, 0.0], 0.1, 5.0)),
                      NeuralAdaptiveController(), 1e-3)  # fmt: skip
    with pytest.raises(NotResetError) as caught:
        loop.step(np.zeros(3), np.zeros(3))
    error = caught.value
    assert (error.owner, error.called, error.reset) == ("ClosedLoop", "step", "reset(q0)")
    assert str(error) == "ClosedLoop: call reset(q0) before step"
    assert isinstance(error, NnacError) and not isinstance(error, ConfigurationError)
    with pytest.raises(NotResetError) as caught:
        loop.save_weights("unused")
    assert caught.value.called == "save_weights"
    with pytest.raises(NotResetError) as caught:
        NeuralAdaptiveController().load_state(np.zeros(3))
    assert (caught.value.owner, caught.value.called) == ("controller", "load_state")


# ------------------------------------------------------------------ SingularConfigurationError


def test_a_singular_start_carries_the_posture_and_the_singular_values():
    q0 = np.zeros(3)  # stretched out along x: the tool cannot move along x
    scenario = _planar_scenario(PLANAR, q0, duration=0.1)
    with pytest.raises(SingularConfigurationError) as caught:
        scenario.prepare()
    error = caught.value
    independent = np.linalg.svd(_planar_jacobian(_lengths(PLANAR), q0), compute_uv=False)
    np.testing.assert_array_equal(error.q, q0)
    np.testing.assert_allclose(error.singular_values, independent, atol=1e-12)
    assert error.sigma_min == pytest.approx(independent[-1], abs=1e-12)
    assert error.threshold == pytest.approx(1e-6 * independent[0])
    assert error.sigma_min < error.threshold
    assert error.parameter == "q0" and str(error).startswith("q0: J is singular at the start")
    assert isinstance(error, ConfigurationError) and isinstance(error, NnacError)


def test_a_singular_j_reached_mid_run_carries_where(planar3r):
    task = AugmentedTask(CartesianTask(planar3r, Circle([0.3, 0.8], 0.1, 5.0)), JointDisplacement())
    task.reset(np.array([0.3, 0.9, 0.9]))
    q = np.array([0.4, 0.0, 0.0])  # stretched out: rank 1
    with pytest.raises(SingularConfigurationError) as caught:
        task.measure(q)
    error = caught.value
    independent = np.linalg.svd(_planar_jacobian(_lengths(PLANAR), q), compute_uv=False)
    np.testing.assert_array_equal(error.q, q)
    np.testing.assert_allclose(error.singular_values, independent, atol=1e-12)
    assert error.sigma_min < error.threshold == pytest.approx(1e-6 * independent[0])
    assert isinstance(error, NnacError)


def test_the_cartesian_model_of_a_singular_square_j_says_so():
    from nnac.model.task_models import cartesian_model

    robot = Robot(PLANAR, tool_frame="tool", axes="xz", locked_joints={"joint3": 0.0})
    q = np.array([0.2, 0.0])  # links 1 and 2 in line: J (2 × 2) singular
    with pytest.raises(SingularConfigurationError) as caught:
        cartesian_model(robot, q, np.zeros(2))
    lengths = _lengths(PLANAR)
    jacobian = _planar_jacobian(np.array([lengths[0], lengths[1] + lengths[2]]), q)
    independent = np.linalg.svd(jacobian, compute_uv=False)
    np.testing.assert_allclose(caught.value.singular_values, independent, atol=1e-12)
    assert caught.value.threshold == pytest.approx(independent[0] / 1e12)


# ------------------------------------------------------------------ JointLimitError


@pytest.mark.parametrize(("value", "side"), [(9.0, "upper"), (-4.0, "lower")])
def test_a_q0_beyond_a_limit_names_the_joint_the_value_and_the_urdf_limit(value, side):
    q0 = [0.1, value, 0.2]
    with pytest.raises(JointLimitError) as caught:
        _planar_scenario(PLANAR, q0).prepare()
    error = caught.value
    limit = _urdf_joints(PLANAR)["joint2"].find("limit")
    lower, upper = float(limit.get("lower")), float(limit.get("upper"))
    assert (error.joint, error.value, error.side) == ("joint2", value, side)
    assert error.limit == (upper if side == "upper" else lower)
    assert (error.lower, error.upper) == (lower, upper)
    assert str(error) == (
        f"q0: joint 'joint2' at {value:.4g} is outside its limits [{lower:.4g}, {upper:.4g}]"
    )
    assert isinstance(error, ConfigurationError) and isinstance(error, NnacError)


# ------------------------------------------------------------------ EffortLimitError


def test_a_joint_too_weak_for_gravity_carries_its_torque_and_its_effort_limit(tmp_path):
    path = weak_random_arm(tmp_path)
    robot = Robot(path, tool_frame="tool", axes="xyz")
    q0 = np.array([0.3, 0.8, -0.6, 0.4])
    with pytest.raises(EffortLimitError) as caught:
        replace(scenario_for(str(path)), q0=q0).prepare()
    error = caught.value
    efforts = {name: float(j.find("limit").get("effort")) for name, j in _urdf_joints(path).items()
               if j.find("limit") is not None}  # fmt: skip
    torque = np.abs(potential_energy_gravity(robot, q0))
    share = torque / np.array([efforts[name] for name in robot.joint_names])
    joint = int(np.argmax(share))
    assert error.joint == robot.joint_names[joint]
    assert error.limit == pytest.approx(efforts[error.joint])
    assert error.torque == pytest.approx(torque[joint], rel=1e-4)
    assert error.torque > error.allowed * error.limit
    assert error.parameter == "effort" and isinstance(error, NnacError)


# ------------------------------------------------------------------ PathOutOfReachError


def test_a_path_through_the_arms_inner_hole_carries_its_miss(tmp_path):
    # links 0.5, 0.1, 0.1 m: no posture puts the tool nearer the base than 0.3 m
    text = PLANAR.read_text().replace('origin xyz="0.4 0 0"', 'origin xyz="0.1 0 0"')
    path = tmp_path / "hole.urdf"
    path.write_text(text.replace('<origin xyz="0.3 0 0"', '<origin xyz="0.1 0 0"'))
    lengths = _lengths(path)
    inner = lengths[0] - lengths[1:].sum()
    assert inner == pytest.approx(0.3)
    centre, radius = np.array([0.1, 0.0]), 0.05  # within the reach radius, inside the hole
    circle = {"kind": "circle", "radius": radius, "period": 5.0, "centre": centre.tolist()}
    scenario = _planar_scenario(path, [0.1, 0.3, 0.3], duration=5.0, trajectory=circle)
    with pytest.raises(PathOutOfReachError) as caught:
        scenario.prepare()
    error = caught.value
    # no inverse kinematics can miss the nearest point by less than the hole leaves
    nearest = np.linalg.norm(centre) - radius
    assert error.residual >= inner - nearest - 1e-9
    assert error.tolerance == pytest.approx(1e-4 * lengths.sum())
    assert error.residual > error.tolerance
    assert str(error).startswith("trajectory: the desired path is out of reach")
    assert f"misses by {error.residual:.3g} m" in str(error)
    assert isinstance(error, ConfigurationError) and isinstance(error, TrajectoryError)


# ------------------------------------------------------------------ WeightsMismatchError


def test_weights_for_another_task_say_what_differs(planar3r, tmp_path):
    task = CartesianTask(planar3r, Circle([0.9, 0.0], 0.1, 5.0))
    loop = ClosedLoop(task, NeuralAdaptiveController(), 1e-3)
    loop.reset(planar3r.start_posture)
    saved = loop.save_weights(tmp_path / "w")
    augmented = ClosedLoop(
        AugmentedTask(task, JointDisplacement()), NeuralAdaptiveController(), 1e-3
    )
    augmented.reset(planar3r.start_posture)
    with pytest.raises(WeightsMismatchError) as caught:
        augmented.load_weights(saved)
    error = caught.value
    assert error.what == "task_rows" and error.path == saved
    rows = len(planar3r.axes)  # [tool rows, all rows]: strategy 2 adds n − m rows of h
    assert (error.expected, error.actual) == ([rows, planar3r.n], [rows, rows])
    with pytest.raises(WeightsMismatchError) as caught:
        loop.controller.load_state(np.zeros(5))
    assert (caught.value.what, caught.value.actual) == ("size", 5)
    assert caught.value.expected == loop.controller.state().size
    assert isinstance(caught.value, ConfigurationError) and isinstance(caught.value, NnacError)


def test_the_classes_are_exported_and_the_default_scenario_still_runs_its_checks():
    import nnac

    for name in ("SingularConfigurationError", "NotResetError", "JointLimitError",
                 "EffortLimitError", "PathOutOfReachError", "WeightsMismatchError"):  # fmt: skip
        assert name in nnac.__all__ and issubclass(getattr(nnac, name), NnacError)
    default_scenario().prepare()  # none of the checks refuses the default
