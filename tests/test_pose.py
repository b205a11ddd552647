"""Pose tasks: the orientation rows, their error on SO(3), the slerp, strategy 2's exact J_h, runs.

Checked against independent computations: rotation rates from finite differences of Pinocchio's
forward kinematics, orientation errors recomputed from the logged joints on a separate model.
"""

from __future__ import annotations

import functools
import json
from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest
from conftest import random_configuration

from nnac import Robot
from nnac.app.cli import main
from nnac.control.controllers.base import TaskSignals
from nnac.exceptions import ConfigurationError, TaskAxesError
from nnac.model.orientation import rotation_difference
from nnac.setup.presets import scenario_for
from nnac.tasks.augmented import AugmentedTask, NullSpace
from nnac.tasks.cartesian import CartesianTask
from nnac.tasks.criteria import RestPosture
from nnac.trajectories import (
    Circle,
    ConstantOrientation,
    MinimumJerkLine,
    MinimumJerkSlerp,
    PoseTrajectory,
)

ARMS = ("panda", "ur5", "xarm7")


@functools.cache
def pose_robot(name: str) -> Robot:
    return Robot.load(name, orientation="full")


def _rotation(robot, q):
    """R(q) of the tool from a separate Pinocchio data (not the robot's own)."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    return data.oMf[robot.tool_frame_id].rotation.copy()


def _hold_still(robot, q0):
    start = robot.position(q0)
    return PoseTrajectory(
        MinimumJerkLine(start[:3], start[:3], 1.0), ConstantOrientation(start[3:])
    )


@pytest.mark.parametrize("name", ARMS)
def test_angular_rows_give_the_finite_difference_rotation_rate(name, rng):
    robot = pose_robot(name)
    assert robot.m == 6 and robot.position_rows == 3
    step = 1e-6
    for _ in range(4):
        q = random_configuration(robot, rng, spread=1.0)
        qd = rng.normal(size=robot.n)
        _, jacobian = robot.kinematics(q)
        rate = pin.log3(_rotation(robot, q + step * qd) @ _rotation(robot, q - step * qd).T)
        rate /= 2 * step
        omega = jacobian[3:] @ qd
        assert np.linalg.norm(omega - rate) <= 1e-6 * np.linalg.norm(rate)
        # the position rows are the world-aligned linear velocity, as before
        x_plus, x_minus = robot.position(q + step * qd), robot.position(q - step * qd)
        np.testing.assert_allclose(jacobian[:3] @ qd, (x_plus - x_minus)[:3] / (2 * step),
                                   rtol=1e-6, atol=1e-9)  # fmt: skip


@pytest.mark.parametrize("name", ARMS)
def test_the_orientation_error_moves_at_omega_minus_omega_d(name, rng):
    robot = pose_robot(name)
    q0 = random_configuration(robot, rng, spread=1.0)
    qd = rng.normal(size=robot.n)
    start = robot.position(q0)[3:]
    goal = pin.log3(pin.exp3(np.array([0.3, -0.2, 0.5])) @ pin.exp3(start))
    turn = MinimumJerkSlerp(start, goal, 2.0)
    task = CartesianTask(robot, PoseTrajectory(MinimumJerkLine(robot.position(q0)[:3],
                                                               robot.position(q0)[:3], 1.0), turn))  # fmt: skip
    t0, step = 0.7, 1e-6

    def error(t, offset):
        desired = turn.at(t0 + t)
        x, xd = task.relative(
            robot.position(q0 + offset + t * qd), np.r_[np.zeros(3), desired.position]
        )
        assert np.all(xd[3:] == 0.0)
        return x[3:]

    omega_d = turn.at(t0).velocity
    for offset in (np.zeros(robot.n), 0.02 * rng.normal(size=robot.n)):
        _, jacobian = robot.kinematics(q0 + offset)
        rate = (error(step, offset) - error(-step, offset)) / (2 * step)
        relative_rate = jacobian[3:] @ qd - omega_d
        e = np.linalg.norm(error(0.0, offset))
        # exactly ω − ω_d where the tool's orientation is the desired one; to first order in e
        # elsewhere (the error of the approximation is of order e·|ω − ω_d|)
        bound = 1e-6 + e * np.linalg.norm(relative_rate)
        assert np.linalg.norm(rate - relative_rate) <= bound * np.linalg.norm(relative_rate)


def test_at_the_desired_orientation_the_rate_is_exact(rng):
    robot = pose_robot("panda")
    q = random_configuration(robot, rng, spread=1.0)
    qd = rng.normal(size=robot.n)
    turn = MinimumJerkSlerp(robot.position(q)[3:], [0.1, 0.2, 0.3], 3.0, delay=0.0)
    # at t = 0 the slerp is at rest at R(q): e = 0 and ė = ω exactly
    step = 1e-6

    def error(t):
        return rotation_difference(robot.position(q + t * qd)[3:], turn.at(t).position)

    assert np.linalg.norm(error(0.0)) < 1e-12
    _, jacobian = robot.kinematics(q)
    rate = (error(step) - error(-step)) / (2 * step)
    np.testing.assert_allclose(rate, jacobian[3:] @ qd, rtol=1e-6, atol=1e-9)


def test_the_error_does_not_jump_where_the_rotation_vectors_wrap():
    robot = pose_robot("ur5")
    q0 = robot.start_posture
    task = CartesianTask(robot, _hold_still(robot, q0))
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    desired = np.r_[np.zeros(3), np.pi * axis]  # a half turn: its rotation vector is at the wrap
    angles = np.linspace(np.pi - 0.1, np.pi + 0.1, 201)
    measured = np.array([pin.log3(pin.exp3(a * axis)) for a in angles])
    jumps = np.linalg.norm(np.diff(measured, axis=0), axis=1)
    assert jumps.max() > 6.0  # the measured rotation vector flips across the wrap…
    errors = np.array([task.relative(np.r_[np.zeros(3), r], desired)[0][3:] for r in measured])
    # …its error against the desired half turn goes smoothly from −0.1 to +0.1 rad about the axis
    np.testing.assert_allclose(errors, (angles - np.pi)[:, None] * axis, atol=1e-9)


def test_the_slerp_rates_are_the_rotations_own():
    start, goal = np.array([np.pi - 0.2, 0.0, 0.0]), np.array([-(np.pi - 0.2), 0.1, 0.0])
    turn = MinimumJerkSlerp(start, goal, 2.0, delay=0.5)
    times = np.linspace(0.0, 3.0, 3001)
    samples = turn.sample(times)
    rotations = [pin.exp3(r) for r in samples.position]
    np.testing.assert_allclose(rotations[0], pin.exp3(start), atol=1e-12)
    np.testing.assert_allclose(rotations[-1], pin.exp3(goal), atol=1e-12)
    dt = times[1] - times[0]
    rate = np.array([pin.log3(rotations[k + 1] @ rotations[k - 1].T) / (2 * dt)
                     for k in range(1, len(times) - 1)])  # fmt: skip
    np.testing.assert_allclose(samples.velocity[1:-1], rate, atol=2e-6)
    acceleration = (samples.velocity[2:] - samples.velocity[:-2]) / (2 * dt)
    # away from the two instants where the jerk jumps (the ends of the motion)
    smooth = np.min(np.abs(times[1:-1, None] - [0.5, 2.5]), axis=1) > 1.5 * dt
    np.testing.assert_allclose(samples.acceleration[1:-1][smooth], acceleration[smooth], atol=2e-5)
    # the shortest way: through the wrap of the rotation vector (0.4 rad about −x … not 5.9 rad)
    assert np.linalg.norm(samples.velocity, axis=1).max() * 2.0 < 1.0
    assert np.all(samples.velocity[times < 0.5] == 0.0) and np.all(samples.velocity[-1] == 0.0)
    with pytest.raises(ConfigurationError, match="half turn from the start"):
        MinimumJerkSlerp([0.0, 0.0, 0.0], [np.pi, 0.0, 0.0], 1.0)


def test_the_augmented_pose_task_relates_its_tool_rows_only():
    robot = pose_robot("panda")
    q0 = robot.start_posture
    task = AugmentedTask(CartesianTask(robot, _hold_still(robot, q0)), RestPosture(q0))
    task.reset(q0)
    x, _ = task.measure(q0 + 0.05)
    xd = np.r_[task.desired(np.array([0.0])).position[0]]
    related, zero = task.relative(x, xd)
    np.testing.assert_allclose(related[3:6], rotation_difference(x[3:6], xd[3:6]), atol=1e-15)
    assert np.all(zero[3:6] == 0.0)
    np.testing.assert_array_equal(related[6:], x[6:])  # h unchanged
    np.testing.assert_array_equal(related[:3], x[:3])


def test_a_pose_task_needs_six_joints_and_the_whole_position():
    with pytest.raises(
        ConfigurationError, match=r"^task: a pose task has 6 rows .* but only 3 joints .*tracked$"
    ):
        Robot.load("planar3r", orientation="full")
    with pytest.raises(TaskAxesError, match=r"a pose task controls the whole position"):
        Robot.load("panda", axes="xz", orientation="full")
    with pytest.raises(ConfigurationError, match=r"orientation: unknown 'half'"):
        Robot.load("panda", orientation="half")


def test_the_circle_at_constant_orientation_is_placed_for_a_pose_task():
    scenario = replace(scenario_for("ur5"), task_kind="pose")
    prepared = scenario.prepare()
    trajectory = prepared.trajectory
    assert isinstance(trajectory, PoseTrajectory) and isinstance(trajectory.position, Circle)
    samples = trajectory.sample(np.linspace(0.0, 5.0, 51))
    start = prepared.robot.position(prepared.q0)
    np.testing.assert_allclose(samples.position[0], start, atol=1e-12)
    for r in samples.position[:, 3:]:  # the start orientation throughout, at rest
        assert np.linalg.norm(rotation_difference(r, start[3:])) < 1e-12
    assert np.all(samples.velocity[:, 3:] == 0.0) and np.all(samples.acceleration[:, 3:] == 0.0)
    assert prepared.controller.gains.kv.__len__() == 6


def test_a_pose_run_logs_the_orientation_error_it_had(tmp_path):
    """Recomputed from the logged joints on a separate model: e_o = log₃(R(q) R_d(t)ᵀ)."""
    robot = pose_robot("ur5")
    start = robot.position(robot.start_posture)[3:]
    goal = pin.log3(pin.exp3(np.array([0.2, 0.0, -0.1])) @ pin.exp3(start)).tolist()
    table = {"robot": {"name": "ur5", "task": "pose"},
             "trajectory": {"orientation_goal": goal, "orientation_duration": 0.4}}  # fmt: skip
    from nnac.setup.overrides import apply_overrides

    scenario = replace(apply_overrides(scenario_for("ur5"), table), duration=0.6)
    prepared = scenario.prepare()
    assert isinstance(prepared.trajectory.orientation, MinimumJerkSlerp)
    log = prepared.run()
    assert log.status in ("complete", "degraded")
    robot = prepared.robot
    desired = prepared.trajectory.sample(log.t)
    recomputed = np.array([pin.log3(_rotation(robot, q) @ pin.exp3(r).T)
                           for q, r in zip(log.q, desired.position[:, 3:], strict=True)])  # fmt: skip
    np.testing.assert_allclose(log.e_orientation, recomputed, atol=1e-9)
    np.testing.assert_allclose(log.e, log.x[:, :3] - desired.position[:, :3], atol=1e-12)
    window = log.t >= log.t[-1] - 5.0 - 1e-12
    rms = np.sqrt(np.mean(np.sum(recomputed[window] ** 2, axis=1)))
    summary = log.summary()
    assert summary["rms_orientation_error_last_5s_rad"] == pytest.approx(rms, rel=1e-9)
    assert summary["peak_orientation_error_rad"] == pytest.approx(
        np.linalg.norm(recomputed, axis=1).max(), rel=1e-9
    )
    # the position error is the position rows' alone (metres, not radians mixed in)
    position = np.sqrt(np.mean(np.sum((log.x[window, :3] - desired.position[window, :3]) ** 2, 1)))
    assert log.rms_error() == pytest.approx(position, rel=1e-12)
    assert log.metadata["position_rows"] == 3 and log.metadata["orientation"] == "full"


def test_orientation_keys_need_a_pose_task():
    from nnac.setup.overrides import apply_overrides

    scenario = apply_overrides(scenario_for("ur5"), {"trajectory": {"orientation_goal": [0, 0, 1]}})
    with pytest.raises(ConfigurationError, match="orientation_goal: needs a pose task"):
        scenario.prepare()


def test_nnac_run_and_info_take_a_pose_task(tmp_path, capsys):
    code = main(["run", "--robot", "ur5", "--task", "pose", "--duration", "0.3", "--quiet",
                 "--out", str(tmp_path / "run")])  # fmt: skip
    assert code == 0, capsys.readouterr().err
    summary = json.loads((tmp_path / "run" / "log.json").read_text())["summary"]
    assert summary["rms_orientation_error_last_5s_rad"] >= 0.0
    assert main(["info", "ur5", "--task", "pose"]) == 0
    out = capsys.readouterr().out
    assert "task rows: position 'xyz', orientation (3 rows) (m = 6), n = 6" in out
    assert main(["run", "--robot", "planar3r", "--task", "pose", "--duration", "0.1"]) == 2
    assert "a pose task has 6 rows" in capsys.readouterr().err


@pytest.mark.parametrize(("name", "strategy"), [("panda", "augmented"), ("xarm7", "augmented"),
                                                ("ur5", "cartesian")])  # fmt: skip
def test_pose_gains_keep_the_design_bandwidth_inside_the_loop_margin(name, strategy):
    from test_zero_tuning import independent_loop_rate

    from nnac.setup import tuning

    scenario = replace(scenario_for(name), task_kind="pose").with_strategy(strategy)
    prepared = scenario.prepare()
    task, gains = prepared.task, prepared.controller.gains
    task.reset(prepared.q0)
    _, jacobian = task.measure(prepared.q0)
    rate = independent_loop_rate(
        prepared.robot, jacobian, prepared.controller.feedback_damping(), prepared.q0
    )
    assert rate * scenario.period <= 0.5 * (1 + 1e-6)
    # the coupled position and orientation rows do not force the bandwidth down (with Λ_x,ii as
    # each row's inertia the Panda's and the xArm7's loops would be cut to about half of it)
    assert prepared.tuning.report["bandwidth_rad_s"] == tuning.BANDWIDTH
    # e-modification: every row's Ĥ* output layer leaks at the design rate, whatever its Γ
    rows = task.dimension
    leaks = gains.kappa_rows(rows) * gains.gamma_h_output * gains.row_factors(rows)
    np.testing.assert_allclose(leaks, tuning.LEAK, rtol=1e-9)


def test_compare_runs_the_baselines_on_a_pose_task(tmp_path):
    from nnac.app.compare import compare

    scenario = replace(scenario_for("ur5"), task_kind="pose", duration=0.3)
    rows = compare(scenario, tmp_path)
    names = [row["name"] for row in rows]
    assert "neural, strategy 2 (paper)" not in names  # a 6-joint arm has no redundancy left
    assert "OSC, exact model" in names and len(names) == 5
    header = (tmp_path / "table.md").read_text().splitlines()[0]
    # a 0.3 s run: its RMS is over all of it, and the header says so
    assert "RMS orientation error, whole 0.3 s run [°]" in header and "last 5 s" not in header
    for row in rows:
        assert np.isfinite(row["rms_orientation_last_5s_deg"])


def test_the_pd_baseline_is_softer_on_orientation_rows():
    from nnac.control.controllers.pd import ROTATION_SHARE, CartesianPD

    robot = pose_robot("ur5")
    task = CartesianTask(robot, _hold_still(robot, robot.start_posture))
    pd = CartesianPD(kp=200.0, kd=20.0)
    pd.reset(task, 1e-3)
    np.testing.assert_array_equal(pd.feedback_damping(), [20.0] * 3 + [20.0 * ROTATION_SHARE] * 3)
    signals_e = np.r_[0.01, 0.0, 0.0, 0.01, 0.0, 0.0]
    q = robot.start_posture
    jacobian = robot.jacobian(q)
    zeros = np.zeros(6)
    tau = pd.compute(TaskSignals(q, np.zeros(6), signals_e, jacobian, zeros, zeros, zeros))
    force = np.array([-2.0, 0.0, 0.0, -2.0 * ROTATION_SHARE, 0.0, 0.0])  # −K_p e per row
    np.testing.assert_allclose(tau, jacobian.T @ force, atol=1e-12)


# ---------------------------------------------------------------- the axis task (pose5)


@functools.cache
def axis_robot(name: str) -> Robot:
    return Robot.load(name, orientation="axis")


@pytest.mark.parametrize("name", ARMS)
def test_the_axis_rows_are_an_exact_chart(name, rng):
    robot = axis_robot(name)
    assert robot.m == 5
    step = 1e-6
    for _ in range(4):
        q = robot.start_posture + 0.3 * rng.normal(size=robot.n)
        qd = rng.normal(size=robot.n)
        _, jacobian = robot.kinematics(q)
        rate = (robot.position(q + step * qd) - robot.position(q - step * qd)) / (2 * step)
        assert np.linalg.norm(jacobian @ qd - rate) <= 1e-6 * np.linalg.norm(rate)
        # J̇ and every ∂J/∂q_k against differences of J
        j_dot = (robot.jacobian(q + step * qd) - robot.jacobian(q - step * qd)) / (2 * step)
        exact = robot.jacobian_time_derivative(q, qd)
        assert np.linalg.norm(exact - j_dot) <= 1e-6 * np.linalg.norm(j_dot)
        np.testing.assert_allclose(np.einsum("kin,k->in", robot.jacobian_derivatives(q), qd),
                                   exact, atol=1e-9 * np.abs(exact).max())  # fmt: skip


def test_the_axis_task_leaves_the_rotation_about_the_axis_free(rng):
    full, axis = pose_robot("panda"), axis_robot("panda")
    q = axis.start_posture + 0.2 * rng.normal(size=axis.n)
    free = NullSpace(axis.jacobian(q)).basis  # (7, 2): one more direction than the full pose's
    pinned = NullSpace(full.jacobian(q)).basis  # (7, 1)
    assert free.shape[1] == 2 and pinned.shape[1] == 1
    extra = free @ np.linalg.svd(pinned.T @ free)[2][-1]  # the free direction the full pose pins
    _, frame = full.kinematics(q)
    twist = frame @ extra
    approach = full.tool_rotation(q)[:, 2]
    np.testing.assert_allclose(twist[:3], 0.0, atol=1e-10)  # the tool stays put …
    np.testing.assert_allclose(
        np.cross(twist[3:], approach), 0.0, atol=1e-10
    )  # … and turns about a
    assert np.linalg.norm(twist[3:]) > 0.1


def test_the_axis_rows_follow_a_slerp_exactly_and_refuse_a_turn_out_of_their_chart():
    from nnac.exceptions import TrajectoryError

    robot = axis_robot("ur5")
    q0 = robot.start_posture
    start = pin.log3(robot.tool_rotation(q0))
    goal = pin.log3(pin.exp3(np.array([0.5, 0.0, 0.3])) @ pin.exp3(start))
    line = MinimumJerkLine(robot.position(q0)[:3], robot.position(q0)[:3], 1.0)
    task = CartesianTask(robot, PoseTrajectory(line, MinimumJerkSlerp(start, goal, 2.0)))
    times = np.linspace(0.0, 2.0, 2001)
    samples = task.desired(times)
    assert samples.position.shape == (2001, 5)
    np.testing.assert_allclose(samples.position[0], robot.position(q0), atol=1e-12)
    dt = times[1] - times[0]
    np.testing.assert_allclose(samples.velocity[1:-1, 3:],
                               (samples.position[2:, 3:] - samples.position[:-2, 3:]) / (2 * dt),
                               atol=1e-5)  # fmt: skip
    np.testing.assert_allclose(samples.acceleration[2:-2, 3:],
                               (samples.velocity[3:-1, 3:] - samples.velocity[1:-3, 3:]) / (2 * dt),
                               atol=1e-4)  # fmt: skip
    far = pin.log3(pin.exp3(np.array([1.3, 0.0, 0.0])) @ pin.exp3(start))  # 74° from the start axis
    task.replace_trajectory(PoseTrajectory(line, MinimumJerkSlerp(start, far, 2.0)))
    with pytest.raises(TrajectoryError, match=r"approach axis turns 6[0-9]° from the start"):
        task.desired(times)


def test_nnac_runs_an_axis_task(tmp_path, capsys):
    code = main(["run", "--robot", "ur5", "--task", "pose5", "--strategy", "augmented",
                 "--duration", "0.3", "--quiet", "--out", str(tmp_path / "run")])  # fmt: skip
    assert code == 0, capsys.readouterr().err
    log = json.loads((tmp_path / "run" / "log.json").read_text())
    assert log["summary"]["rms_orientation_error_last_5s_rad"] >= 0.0
    assert main(["info", "ur5", "--task", "pose5"]) == 0
    assert "position 'xyz', approach axis (2 rows) (m = 5), n = 6" in capsys.readouterr().out


def test_an_orientation_the_arm_cannot_take_is_refused_before_the_run():
    from nnac.setup.overrides import apply_overrides

    robot = pose_robot("panda")
    flipped = pin.log3(
        pin.exp3(np.array([3.0, 0.0, 0.0])) @ robot.tool_rotation(robot.start_posture)
    )
    scenario = apply_overrides(scenario_for("panda"), {
        "robot": {"task": "pose"},
        "trajectory": {"orientation_goal": flipped.tolist(), "orientation_duration": 2.0},
    })  # fmt: skip
    with pytest.raises(ConfigurationError, match=r"cannot turn the tool as asked .* misses the "
                                                 r"orientation by [0-9.]+°"):  # fmt: skip
        scenario.prepare()
