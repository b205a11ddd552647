"""The default strategy ("auto") and the start posture chosen for the path asked."""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np
import pytest

from nnac.app.cli import main
from nnac.exceptions import ConfigurationError, NnacWarning, TrajectoryError
from nnac.model.collection import random_arm_urdf
from nnac.model.robot import Robot
from nnac.setup import placement
from nnac.setup.overrides import apply_overrides
from nnac.setup.path_start import PathStart, _best
from nnac.setup.placement import PathCheck, check_path
from nnac.setup.presets import scenario_for
from nnac.setup.scenario import Scenario, default_scenario
from nnac.setup.scenario_file import scenario_from_table
from nnac.tasks.augmented import AugmentedTask
from nnac.tasks.cartesian import CartesianTask


def _random_arm(tmp_path, seed: int, joints: int | None = None) -> str:
    path = tmp_path / f"random{seed}.urdf"
    path.write_text(random_arm_urdf(seed, joints))
    return str(path)


def _scenario(urdf: str, **robot) -> Scenario:
    return apply_overrides(scenario_for(urdf), {"robot": {"tool": "tool", "axes": "xyz", **robot}})


@pytest.mark.parametrize("joints", [3, 4, 5, 7])
def test_auto_runs_strategy_2_exactly_where_the_arm_is_redundant(tmp_path, joints):
    scenario = _scenario(_random_arm(tmp_path, 11, joints))
    robot = scenario.robot()
    kind, why = scenario.strategy_choice(robot)
    assert (robot.n, robot.m) == (joints, 3)
    assert kind == ("augmented" if joints > 3 else "cartesian")
    assert f"n = {joints} joints for m = 3 task rows" in why and why.startswith("auto")
    assert scenario.strategy_kind == kind


def test_a_pose_task_counts_its_orientation_rows(tmp_path):
    scenario = _scenario(_random_arm(tmp_path, 11, 5), task="pose5")  # m = 5: no redundancy
    assert scenario.strategy_choice(scenario.robot())[0] == "cartesian"


def test_the_papers_scenario_keeps_strategy_1_and_every_other_default_is_auto(planar3r):
    assert default_scenario().strategy_choice(planar3r)[0] == "cartesian"
    assert scenario_for("planar3r").strategy_kind == "cartesian"
    assert scenario_from_table({"robot": {"name": "planar3r"}}).strategy_kind == "cartesian"
    # the same arm with nothing named: it is redundant, so auto gives strategy 2
    assert Scenario().strategy_choice(planar3r)[0] == "augmented"
    assert scenario_for("panda").strategy["kind"] == "auto"
    assert scenario_for("my_arm.urdf").strategy["kind"] == "auto"


def test_an_explicit_strategy_wins_over_auto(planar3r):
    for kind in ("cartesian", "augmented"):
        assert Scenario().with_strategy(kind).strategy_choice(planar3r) == (
            kind,
            "as the scenario names it (n = 3 joints for m = 2 task rows)",
        )
    with pytest.raises(ConfigurationError, match="valid: auto, cartesian, augmented"):
        _ = Scenario(strategy={"kind": "both"}).strategy_kind


def test_strategy_1_on_a_redundant_arm_warns_once_in_each_interfaces_terms():
    scenario = replace(scenario_for("planar3r"), gain_mode="auto", duration=1.0)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        scenario.with_strategy("cartesian").prepare()
    found = [w.message for w in caught if isinstance(w.message, NnacWarning)]
    self_motion = [w for w in found if "self-motion" in str(w)]
    assert len(self_motion) == 1
    assert 'strategy "augmented"' in str(self_motion[0]) and "--" not in str(self_motion[0])
    assert "--strategy augmented" in self_motion[0].for_command_line()
    assert "redundant joint" in str(self_motion[0]) and "% of an effort limit" in str(
        self_motion[0]
    )


def test_the_papers_own_run_and_strategy_2_give_no_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error", NnacWarning)
        default_scenario().prepare()
        replace(scenario_for("planar3r"), gain_mode="auto").with_strategy("augmented").prepare()


def test_the_run_says_which_strategy_and_why(tmp_path, capsys):
    code = main(["run", "--duration", "0.2", "--no-figures", "--quiet", "--out", str(tmp_path / "a"),
                 "--gains", "auto", "--strategy", "auto"])  # fmt: skip
    out = capsys.readouterr().out
    assert code == 0
    assert "nnac: strategy 2 (augmented): auto: n = 3 joints for m = 2 task rows" in out
    assert out.index("strategy 2") < out.index("nnac: run:")  # before the run's summary table


# ------------------------------------------------------------------ the start chosen for the path


def _unfit_radius(robot: Robot) -> float:
    """A radius the arm's own start cannot carry in any plane (checked), as a share of the reach."""
    reach = robot.start_report().reach
    for share in (0.2, 0.25, 0.3):
        try:
            placement.place_circle(robot, robot.start_posture, share * reach)
        except TrajectoryError:
            return share * reach
    pytest.fail("every radius tried fits the arm's own start: pick another arm")


def test_the_start_is_chosen_for_a_radius_its_own_start_cannot_carry(tmp_path):
    scenario = _scenario(_random_arm(tmp_path, 214))  # 3 joints: strategy 1, no self-motion
    robot = scenario.robot()
    radius = _unfit_radius(robot)
    asked = apply_overrides(scenario, {"trajectory": {"radius": radius}})
    asked = replace(asked, duration=5.0)
    chosen = asked.path_start(robot)
    assert isinstance(chosen, PathStart) and chosen.index > 0
    assert not np.array_equal(chosen.q, robot.start_posture)
    prepared = asked.prepare()
    np.testing.assert_array_equal(prepared.q0, chosen.q)
    assert prepared.trajectory.radius == pytest.approx(radius)
    assert any("chosen for the path" in note for note in prepared.notes)
    # independently of the search's own check: the closed loop carries the circle, off the stops
    log = prepared.run()
    assert log.status == "complete"
    assert log.stopped.mean() == 0.0 and log.saturated.mean() < 0.01
    tool = log.x - log.x[0]
    assert np.ptp(np.linalg.norm(tool, axis=1)) == pytest.approx(2 * radius, rel=0.05)


def test_the_default_path_keeps_the_arms_own_start(tmp_path):
    scenario = _scenario(_random_arm(tmp_path, 214))
    robot = scenario.robot()
    assert scenario.path_start(robot) is None
    np.testing.assert_array_equal(scenario.initial_configuration(robot), robot.start_posture)


def test_a_radius_no_start_carries_is_refused_with_the_closest_figure(tmp_path):
    scenario = _scenario(_random_arm(tmp_path, 214))
    reach = scenario.robot().start_report().reach
    asked = apply_overrides(scenario, {"trajectory": {"radius": 0.49 * reach}})
    with pytest.raises(TrajectoryError, match=r"none of the \d+ start postures tried carries the "
                       r"path on random214; the closest: .*(limit|singularity|reach|miss)"):  # fmt: skip
        asked.prepare()


def test_a_path_fixed_in_space_starts_on_it(tmp_path):
    scenario = _scenario(_random_arm(tmp_path, 214))
    robot = scenario.robot()
    start = robot.position(robot.start_posture)
    centre = start + np.array([0.03, 0.02, -0.04])
    asked = apply_overrides(scenario, {"trajectory": {"centre": centre.tolist(), "radius": 0.05,
                                                      "u": [1, 0, 0], "v": [0, 1, 0]}})  # fmt: skip
    q0 = asked.initial_configuration(robot)
    first = asked.build_trajectory(robot).sample(np.zeros(1)).position[0]
    np.testing.assert_allclose(robot.position(q0), first, atol=1e-6)
    assert np.all(q0 >= robot.lower_limits) and np.all(q0 <= robot.upper_limits)


def _check(sigma: float, margin: float = 0.2) -> PathCheck:
    return PathCheck(sigma, 1.0, 0.1, margin, "j1", 0.1, "j1", 0.0)


def test_ties_go_to_the_posture_nearest_the_middle_then_the_earliest(tmp_path):
    robot = Robot(_random_arm(tmp_path, 11, 3), tool_frame="tool", axes="xyz")
    middle = 0.5 * (robot.lower_limits + robot.upper_limits)
    off = middle + 0.3 * (robot.upper_limits - middle)
    found = [(0, off, None, _check(0.5)), (1, middle, None, _check(0.5 * (1 + 1e-9))),
             (2, middle, None, _check(0.5))]  # fmt: skip
    assert _best(robot, found, 1.0)[0] == 1  # a tie within 1e-6: the middle, then the earlier
    found[0] = (0, off, None, _check(0.6))
    assert _best(robot, found, 1.0)[0] == 0  # a real difference wins
    found[0] = (0, off, None, _check(0.9, margin=0.01))
    assert _best(robot, found, 1.0)[0] == 1  # a path that keeps clear of the limits first


def test_the_chosen_start_is_deterministic(tmp_path):
    urdf = _random_arm(tmp_path, 214)
    first = _scenario(urdf)
    robot = first.robot()
    radius = _unfit_radius(robot)
    asked = apply_overrides(first, {"trajectory": {"radius": radius}})
    again = Robot(urdf, tool_frame="tool", axes="xyz")  # a second load: nothing cached
    np.testing.assert_array_equal(asked.path_start(robot).q, asked.path_start(again).q)
    check = check_path(robot, asked.path_start(robot).q, asked.build_trajectory(robot), 5.0)
    assert check.problem(robot.start_report().reach) is None


def test_strategy_auto_prepares_an_augmented_task_on_a_redundant_arm(tmp_path):
    scenario = replace(_scenario(_random_arm(tmp_path, 205)), duration=1.0)  # 5 joints
    prepared = scenario.prepare()
    assert isinstance(prepared.task, AugmentedTask)
    assert not isinstance(
        replace(scenario, strategy={"kind": "cartesian"}).prepare().task, AugmentedTask
    ) and isinstance(prepared.task.cartesian, CartesianTask)


def test_a_wrong_path_entry_is_refused_as_itself_not_as_no_start_found(tmp_path):
    scenario = _scenario(_random_arm(tmp_path, 214))
    asked = apply_overrides(scenario, {"trajectory": {"radius": 0.05, "bogus": 1}})
    with pytest.raises(
        ConfigurationError, match=r"^\[trajectory\] \(circle\): unknown key 'bogus'"
    ):
        asked.prepare()
