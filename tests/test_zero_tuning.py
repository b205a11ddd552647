"""Any serial arm with nothing tuned by hand: start posture, path, gains and the checks before a run.

The collection is every serial arm of example-robot-data (``nnac.model.collection``) and random arms; the
checks here are independent of the code they test where they can be: σ_min(J) from finite
differences of the tool position, gravity from finite differences of yourdfpy's potential energy, the
loop's fastest rate from a Cholesky-symmetrised eigenproblem.
"""

from __future__ import annotations

import re
import warnings
from dataclasses import replace

import numpy as np
import pytest
from conftest import weak_random_arm

from nnac import ConfigurationError, Robot
from nnac.app.cli import main
from nnac.exceptions import NnacWarning, SimulationDivergedError
from nnac.model.collection import example_robot_data_arms, random_arms
from nnac.setup.overrides import apply_overrides
from nnac.setup.presets import scenario_for
from nnac.setup.scenario import Scenario
from nnac.sim.simulation import SimulationLog

ARMS = {entry.name: entry for entry in example_robot_data_arms()}


@pytest.fixture(scope="module")
def random_collection(tmp_path_factory):
    return random_arms(tmp_path_factory.mktemp("random"), 8)


def load(entry) -> Robot:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NnacWarning)
        return Robot(entry.urdf, tool_frame=entry.tool, axes=entry.axes)


def finite_difference_jacobian(robot: Robot, q: np.ndarray, step: float = 1e-6) -> np.ndarray:
    columns = []
    for k in range(robot.n):
        dq = np.zeros(robot.n)
        dq[k] = step
        columns.append((robot.position(q + dq) - robot.position(q - dq)) / (2 * step))
    return np.stack(columns, axis=1)


def check_start_posture(robot: Robot) -> None:
    start = robot.start_report()
    q = start.q
    span = robot.upper_limits - robot.lower_limits
    bounded = np.isfinite(span)
    nearer = np.minimum(q - robot.lower_limits, robot.upper_limits - q)
    assert np.all(nearer[bounded] >= 0.019 * span[bounded]), "the start posture is at a limit"
    sigma = np.linalg.svd(finite_difference_jacobian(robot, q), compute_uv=False)[-1]
    assert sigma >= 0.05 * start.reach, f"singular start: σ_min = {sigma:.3g} m/rad"
    assert sigma == pytest.approx(start.sigma_min, rel=1e-5)


@pytest.mark.parametrize("name", sorted(ARMS))
def test_the_chosen_start_posture_is_inside_the_limits_and_not_singular(name):
    check_start_posture(load(ARMS[name]))


def test_random_arms_get_a_start_posture_inside_the_limits_and_not_singular(random_collection):
    for entry in random_collection:
        check_start_posture(load(entry))


def test_the_choice_is_deterministic(random_collection):
    entry = random_collection[0]
    np.testing.assert_array_equal(load(entry).start_posture, load(entry).start_posture)


def independent_loop_rate(robot: Robot, task_jacobian: np.ndarray, damping: np.ndarray, q) -> float:
    """λ_max of M⁻¹JᵀDJ as the largest eigenvalue of the symmetric L⁻¹JᵀDJL⁻ᵀ, M = LLᵀ."""
    lower = np.linalg.cholesky(robot.mass_matrix(q))
    joint = task_jacobian.T @ (damping[:, None] * task_jacobian)
    symmetric = np.linalg.solve(lower, np.linalg.solve(lower, joint).T)
    return float(np.linalg.eigvalsh(0.5 * (symmetric + symmetric.T)).max())


@pytest.mark.parametrize(
    ("name", "strategy"),
    [(name, strategy) for name in ("ur3", "so101", "kinova", "talos_left_arm", "xarm7", "hextilt_arm")
     for strategy in ("cartesian", "augmented")] + [("finger_edu", "cartesian")],
)  # fmt: skip
def test_derived_gains_keep_the_digital_loop_inside_the_margin(name, strategy):
    entry = ARMS[name]
    scenario = apply_overrides(
        scenario_for(str(entry.urdf)), {"robot": {"tool": entry.tool, "axes": entry.axes}}
    ).with_strategy(strategy)
    robot = scenario.robot()
    prepared = scenario.prepare()
    controller, task = prepared.controller, prepared.task
    task.reset(prepared.q0)
    _, jacobian = task.measure(prepared.q0)
    rate = independent_loop_rate(robot, jacobian, controller.feedback_damping(), prepared.q0)
    assert rate * scenario.period <= 0.5 * (1 + 1e-6)  # the documented margin, well inside 2
    assert prepared.tuning.report["loop_rate_dt"] == pytest.approx(rate * scenario.period, rel=1e-6)


def potential_energy_gravity(robot: Robot, q: np.ndarray, step: float = 1e-6) -> np.ndarray:
    """g(q) = ∂U/∂q from yourdfpy's link placements and the URDF masses (not Pinocchio's RNEA)."""
    import yourdfpy

    model = yourdfpy.URDF.load(str(robot.urdf_path), load_meshes=False)
    values = dict(zip(robot.joint_names, q))

    def energy(configuration: dict) -> float:
        model.update_cfg(
            np.array([configuration.get(name, 0.0) for name in model.actuated_joint_names])
        )
        total = 0.0
        for link in model.robot.links:
            if link.inertial is None or link.inertial.mass == 0:
                continue
            origin = np.eye(4) if link.inertial.origin is None else link.inertial.origin
            com = model.get_transform(link.name) @ origin
            total += link.inertial.mass * 9.81 * com[2, 3]
        return total

    gradient = np.empty(robot.n)
    for k, name in enumerate(robot.joint_names):
        plus, minus = dict(values), dict(values)
        plus[name] += step
        minus[name] -= step
        gradient[k] = (energy(plus) - energy(minus)) / (2 * step)
    return gradient


def test_an_arm_too_weak_to_hold_itself_is_refused_before_simulating(tmp_path):
    path = weak_random_arm(tmp_path)
    robot = Robot(path, tool_frame="tool", axes="xyz")
    q0 = [0.3, 0.8, -0.6, 0.4]
    expected = np.abs(potential_energy_gravity(robot, np.array(q0))) / robot.effort_limits
    joint = robot.joint_names[int(np.argmax(expected))]
    out = tmp_path / "out"
    code = main(["run", "--urdf", str(path), "--tool", "tool", "--q0", "0.3,0.8,-0.6,0.4",
                 "--out", str(out), "--quiet"])  # fmt: skip
    assert code == 2
    assert not (out / "log.npz").exists()
    with pytest.raises(ConfigurationError) as refusal:
        replace(scenario_for(str(path)), q0=np.array(q0)).prepare()
    found = re.search(r"joint '(\w+)' needs (\d+) % of its effort limit", str(refusal.value))
    assert found is not None, str(refusal.value)
    assert found.group(1) == joint
    assert float(found.group(2)) == pytest.approx(100 * expected.max(), abs=1.0)


def test_effort_zero_in_the_urdf_means_no_limit_not_no_torque(tmp_path):
    robot = load(ARMS["double_pendulum"])
    assert set(robot.joints_without_effort_limit) == set(robot.joint_names)
    assert np.all(np.isinf(robot.effort_limits))
    scenario = replace(
        apply_overrides(
            scenario_for(str(robot.urdf_path)), {"robot": {"tool": "link3", "axes": "yz"}}
        ),
        duration=0.5,
    )
    with pytest.warns(NnacWarning, match=r"no effort limit \(or 0\) for joints 'joint1', 'joint2'"):
        log = scenario.run()
    assert not log.saturated.any()
    assert np.abs(log.tau).max() > 0.0


def test_joints_off_the_chain_are_locked_at_their_neutral_value():
    robot = load(ARMS["baxter_left_arm"])
    assert robot.n == 7 and all(name.startswith("left_") for name in robot.joint_names)
    assert {"head_pan", "right_s0", "l_gripper_l_finger_joint"} <= set(robot.auto_locked)
    for name, value in robot.auto_locked.items():
        joint = robot.description.joints[name]
        assert value == np.clip(0.0, joint.lower, joint.upper)
    mine = Robot(robot.urdf_path, tool_frame="left_gripper", locked_joints={"head_pan": 0.5})
    assert mine.locked_joints["head_pan"] == 0.5 and "head_pan" not in mine.auto_locked


def test_an_off_chain_joint_whose_range_excludes_zero_is_locked_at_its_nearer_limit(tmp_path):
    path = tmp_path / "y.urdf"
    path.write_text(
        '<robot name="y"><link name="b"/><link name="a"/><link name="t"/><link name="s"/>'
        '<joint name="ja" type="revolute"><parent link="b"/><child link="a"/><axis xyz="0 0 1"/>'
        '<limit lower="-1" upper="1" effort="5" velocity="1"/></joint>'
        '<joint name="jt" type="revolute"><parent link="a"/><child link="t"/><origin xyz="0.3 0 0"/>'
        '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="5" velocity="1"/></joint>'
        '<joint name="js" type="revolute"><parent link="a"/><child link="s"/><axis xyz="0 1 0"/>'
        '<limit lower="0.2" upper="1.0" effort="5" velocity="1"/></joint></robot>'
    )
    robot = Robot(path, tool_frame="t", axes="xy")
    assert robot.auto_locked == {"js": 0.2} and robot.joint_names == ("ja", "jt")


def test_both_strategies_are_checked_before_either_runs(tmp_path, capsys):
    from test_arms import write_four_joint_arm

    urdf = write_four_joint_arm(tmp_path)
    out = tmp_path / "out"
    # the paper's h-row gains are too stiff for this arm's light last link (see test_arms)
    code = main(["run", "--urdf", str(urdf), "--tool", "tip", "--strategy", "both", "--gains",
                 "paper", "--duration", "0.5", "--out", str(out), "--quiet"])  # fmt: skip
    assert code == 2
    assert "strategy augmented cannot run, so neither runs" in capsys.readouterr().err
    assert not list(out.rglob("log.npz"))


def test_both_on_an_arm_without_redundancy_runs_strategy_1_alone(tmp_path, capsys):
    entry = ARMS["finger_edu"]
    out = tmp_path / "out"
    code = main(["run", "--urdf", str(entry.urdf), "--tool", entry.tool, "--axes", entry.axes,
                 "--strategy", "both", "--duration", "0.3", "--no-figures", "--out", str(out),
                 "--quiet"])  # fmt: skip
    assert code == 0
    assert "no redundancy (n = m = 3): strategy 2 does not apply" in capsys.readouterr().out
    assert (out / "cartesian" / "log.npz").is_file() and not (out / "augmented").exists()


def test_negative_numbers_parse_in_q0_and_goal(tmp_path):
    entry = ARMS["twodofs"]
    out = tmp_path / "out"
    code = main(["run", "--urdf", str(entry.urdf), "--tool", entry.tool, "--axes", entry.axes,
                 "--q0", "-0.5,-1.0", "--trajectory", "line", "--goal", "-0.05,-0.1",
                 "--duration", "0.3", "--no-figures", "--out", str(out), "--quiet"])  # fmt: skip
    assert code == 0
    log = SimulationLog.load(out / "log")
    np.testing.assert_allclose(log.q[0], [-0.5, -1.0])
    np.testing.assert_allclose(log.metadata["task"]["trajectory"]["goal"], [-0.05, -0.1])


def test_a_q0_outside_the_urdf_limits_is_refused_with_the_joint_named(tmp_path, capsys):
    entry = ARMS["finger_edu"]
    code = main(["run", "--urdf", str(entry.urdf), "--tool", entry.tool, "--q0", "0,2.0,0",
                 "--out", str(tmp_path / "o")])  # fmt: skip
    assert code == 2
    assert (
        "q0: joint 'finger_upper_to_middle_joint' at 2 is outside its limits [-1.571, 1.571]"
        in capsys.readouterr().err
    )


def test_the_default_circle_is_sized_to_the_arm_and_a_given_radius_wins():
    from nnac.setup.placement import check_path

    for name in ("so101", "ur10"):
        entry = ARMS[name]
        scenario = apply_overrides(
            scenario_for(str(entry.urdf)), {"robot": {"tool": entry.tool, "axes": entry.axes}}
        )
        prepared = scenario.prepare()
        circle = prepared.trajectory
        # the documented size: a tenth of the reach, at most 0.1 m
        assert circle.radius == pytest.approx(min(0.1, 0.1 * prepared.start.reach))
        # it starts at the tool, in the plane of two task axes
        np.testing.assert_allclose(circle.at(0.0).position, prepared.robot.position(prepared.q0))
        assert sorted(np.abs(circle.u).tolist() + np.abs(circle.v).tolist()).count(1.0) == 2
        path = check_path(prepared.robot, prepared.q0, circle, circle.period)
        assert path.residual < 1e-6 and path.limit_margin >= 0
        assert path.sigma_min >= 0.5 * path.sigma_start
        given = apply_overrides(scenario, {"trajectory": {"radius": 0.03}}).prepare()
        assert given.trajectory.radius == 0.03


def test_a_path_out_of_reach_is_refused_before_simulating(tmp_path, capsys):
    entry = ARMS["so101"]
    code = main(["run", "--urdf", str(entry.urdf), "--tool", entry.tool, "--trajectory", "line",
                 "--goal", "2,0,0", "--out", str(tmp_path / "o")])  # fmt: skip
    assert code == 2
    assert "beyond the reach" in capsys.readouterr().err


def test_the_stiffness_refusal_names_the_joint_and_options_that_exist(tmp_path, capsys):
    from test_arms import write_four_joint_arm

    urdf = write_four_joint_arm(tmp_path)
    code = main(["run", "--urdf", str(urdf), "--tool", "tip", "--strategy", "augmented", "--gains",
                 "paper", "--out", str(tmp_path / "o")])  # fmt: skip
    assert code == 2
    err = capsys.readouterr().err
    found = re.search(r"joint '(\w+)' moves most in that mode", err)
    assert found is not None, err
    robot = Robot(urdf, tool_frame="tip")
    lightest = robot.joint_names[int(np.argmin(np.diag(robot.mass_matrix(robot.start_posture))))]
    assert found.group(1) == lightest
    for option in ("--h-kv", "--weights", "--period"):
        assert option in err
    period = float(re.search(r"a control period of at most ([\d.e-]+) s", err).group(1))
    assert period < 1e-3


def test_a_warning_never_suggests_a_longer_period():
    from nnac.control.stability import MARGINAL, UNSTABLE, LoopStiffness

    for product in (1.2, 1.9):  # warned, not refused: 2/λ would be longer than dt
        stiffness = LoopStiffness(product / 1e-3, 1e-3, "j", np.array([product / 1e-3]))
        assert MARGINAL < stiffness.product < UNSTABLE
        suggested = float(re.search(r"at most ([\d.e-]+) s", stiffness.advice(1)).group(1))
        assert suggested < 1e-3


def test_nnac_info_reports_the_posture_its_margins_and_the_loads(capsys):
    entry = ARMS["ur3"]
    assert main(["info", str(entry.urdf), "--tool", entry.tool]) == 0
    out = capsys.readouterr().out
    robot = load(entry)
    start = robot.start_report()
    assert "start posture (chosen)" in out and f"σ_min(J) = {start.sigma_min:.4g} m/rad" in out
    assert "reach margin" in out and "largest gravity load" in out
    for k, name in enumerate(robot.joint_names):
        row = next(line for line in out.splitlines() if line.strip().startswith(name))
        assert f"{start.q[k]:.3f}" in row and f"{100 * start.gravity_share[k]:.0f}%" in row


def test_derived_gains_are_printed_and_kept_in_the_log(tmp_path, capsys):
    entry = ARMS["so101"]
    out = tmp_path / "out"
    # strategy 2: on this arm strategy 1's free wrist roll spins into its joint limit at once
    code = main(["run", "--urdf", str(entry.urdf), "--tool", entry.tool, "--duration", "0.3",
                 "--strategy", "augmented", "--no-figures", "--out", str(out), "--quiet"])  # fmt: skip
    assert code == 0
    printed = capsys.readouterr().out
    assert "gains auto: ω = " in printed and "start posture [" in printed
    log = SimulationLog.load(out / "log")
    tuning = log.metadata["tuning"]
    assert tuning["gains"] == log.metadata["controller"]["gains"]
    kv = np.asarray(tuning["gains"]["kv"])
    inertia = np.asarray(tuning["task_inertia_kg"])
    omega, zeta = tuning["bandwidth_rad_s"], tuning["damping_ratio"]
    np.testing.assert_allclose(kv, 2 * zeta * omega * inertia)  # K_v = 2ζω Λ_x,ii
    robot = load(entry)
    jacobian = robot.jacobian(np.asarray(log.metadata["q0"]))
    mass = robot.mass_matrix(np.asarray(log.metadata["q0"]))
    khatib = np.linalg.inv(jacobian @ np.linalg.solve(mass, jacobian.T))
    np.testing.assert_allclose(inertia, np.diag(khatib), rtol=1e-9)


def test_the_papers_scenario_keeps_the_papers_gains():
    from nnac.control.controllers import NeuralGains
    from nnac.setup.scenario import default_scenario

    prepared = default_scenario().prepare()
    assert prepared.tuning is None and prepared.controller.gains == NeuralGains()
    np.testing.assert_array_equal(prepared.q0, [0.3, 0.9, 0.9])
    assert prepared.trajectory.radius == 0.2 and prepared.integrator == "rk4"


def test_task_axes_the_arm_cannot_move_along_are_refused_with_a_hint(tmp_path, capsys):
    entry = ARMS["double_pendulum"]
    link2 = entry.urdf.parent / "double_pendulum.urdf"  # its link2 frame sits on joint 2's axis
    code = main(["run", "--urdf", str(link2), "--tool", "link2", "--axes", "yz",
                 "--out", str(tmp_path / "o")])  # fmt: skip
    assert code == 2
    err = capsys.readouterr().err
    assert "cannot move its tool 'link2' along every task axis 'yz'" in err
    assert "the tool moves in 1 dimension(s)" in err


def test_a_frame_named_like_a_joint_is_the_link():
    robot = load(ARMS["so100"])  # 'gripper' is a link and a joint
    frame = robot.model.frames[robot.tool_frame_id]
    assert frame.name == "gripper" and frame.type == __import__("pinocchio").FrameType.BODY


def test_an_arm_that_holds_itself_only_where_it_cannot_move_is_refused(tmp_path, capsys):
    path = weak_random_arm(tmp_path)
    assert main(["run", "--urdf", str(path), "--tool", "tool", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    found = re.search(r"joint '(\w+)' needs (\d+) % of its effort limit", err)
    assert "holds itself against gravity only in postures where its tool can hardly move" in err
    assert found is not None and int(found.group(2)) > 100


def _augmented(entry, **strategy) -> Scenario:
    table = {"robot": {"tool": entry.tool, "axes": entry.axes}, "strategy": {"kind": "augmented"}}
    table["strategy"].update(strategy)
    return apply_overrides(scenario_for(str(entry.urdf)), table)


def test_auto_gains_guard_the_rest_posture_at_the_limits_and_the_papers_do_not(random_collection):
    from nnac.tasks.criteria import LimitGuard, RestPosture

    entry = random_collection[1]
    robot = load(entry)
    guarded = _augmented(entry).criterion(robot)
    assert isinstance(guarded, LimitGuard) and isinstance(guarded.base, RestPosture)
    assert guarded.share == pytest.approx(0.1)
    assert not isinstance(_augmented(entry, limit_guard=0.0).criterion(robot), LimitGuard)
    paper = apply_overrides(_augmented(entry), {"controller": {"gains": "paper"}})
    assert isinstance(paper.criterion(robot), RestPosture)
    assert _augmented(entry, limit_guard=0.25).criterion(robot).share == 0.25


def test_the_guard_keeps_a_light_joint_off_its_limit(tmp_path):
    """random3's rest posture weighs its last joint at 0.1: from the arm's own start (the default
    path's start moves off it, for clearance), without the guard that joint drifts to its stop
    within 6 s; with the default guard the run completes and stays off every limit."""
    entry = random_arms(tmp_path, 4)[3]
    start = load(entry).start_posture
    runs = {}
    for guard in (0.0, "auto"):
        scenario = replace(_augmented(entry, limit_guard=guard), duration=6.0, q0=start)
        prepared = scenario.prepare()
        try:
            runs[guard] = prepared.run()
        except SimulationDivergedError as error:  # the unguarded run diverges after the stop
            runs[guard] = error.log
    low, high = prepared.robot.lower_limits, prepared.robot.upper_limits
    assert runs[0.0].stopped.any()
    assert runs["auto"].status == "complete" and not runs["auto"].stopped.any()
    assert np.min(np.minimum(runs["auto"].q - low, high - runs["auto"].q)) > 0.0


def test_a_limit_guard_out_of_range_is_one_line(tmp_path, capsys):
    code = main(["run", "--strategy", "augmented", "--limit-guard", "0.7", "--duration", "0.1",
                 "--out", str(tmp_path / "o")])  # fmt: skip
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "strategy.limit_guard: must be a share" in err[0], err
