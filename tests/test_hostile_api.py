"""Hostile input at the Python API (issue #30): paths with control characters at every door that
takes one, values that are not real numbers, sizes over the budget, and changes that are refused:
each one NnacError subclass in one line under 1000 characters, and a refused change leaves the
loop exactly as it was (its next steps bit for bit those of a twin that was never asked)."""

from __future__ import annotations

import re

import numpy as np
import pytest
from hostile import LONG, alarm, one_error, spec_file  # noqa: F401 (alarm)

from nnac.checks import PATH_CHARS, checked_path
from nnac.control.loop import BLOCK
from nnac.exceptions import (
    ConfigurationError,
    NnacError,
    SignalError,
    TrajectoryError,
    UnknownRobotError,
)
from nnac.sweep.run import run_sweep
from nnac.sweep.spec import load_spec
from nnac.trajectories import DesiredSamples, Trajectory


def _api_doors(tmp_path):
    from nnac import Robot, SimulationLog
    from nnac.output.plots import save_figure
    from nnac.output.results import ResultsFolder
    from nnac.setup.scenario_file import load_scenario

    bad = f"{tmp_path}/x\x00y"
    return {
        "Robot.load": lambda: Robot.load(bad),
        "Robot": lambda: Robot(bad, tool_frame="tool"),
        "load_scenario": lambda: load_scenario(bad),
        "load_spec": lambda: load_spec(bad),
        "SimulationLog.load": lambda: SimulationLog.load(bad),
        "ResultsFolder": lambda: ResultsFolder(bad).__enter__(),
        "run_sweep": lambda: run_sweep(load_spec(spec_file(tmp_path)), bad, progress=False),
        "save_figure": lambda: save_figure(None, bad + ".png"),
        "checked_path of bytes": lambda: checked_path(b"x", "path"),
        "a path longer than any": lambda: checked_path("a" * (PATH_CHARS + 1), "path"),
        "a name longer than a file's": lambda: Robot.load("r" * 4000),
    }


@pytest.mark.parametrize(
    "door",
    ["Robot.load", "Robot", "load_scenario", "load_spec", "SimulationLog.load", "ResultsFolder",
     "run_sweep", "save_figure", "checked_path of bytes", "a path longer than any",
     "a name longer than a file's"],
)  # fmt: skip
def test_a_control_character_at_an_api_door_is_a_configuration_error(door, tmp_path):
    text = one_error(ConfigurationError, _api_doors(tmp_path)[door])
    assert "embedded null byte" not in text
    assert re.search(r"holds a control character|must be a path|characters long|bytes, more", text)
    assert list(tmp_path.iterdir()) in ([], [tmp_path / "spec.toml"])


def test_a_loop_s_weights_file_with_a_control_character(planar3r, tmp_path):
    from nnac.control.controllers import NeuralAdaptiveController
    from nnac.control.loop import ClosedLoop
    from nnac.tasks.cartesian import CartesianTask
    from nnac.trajectories import Circle

    start = planar3r.position(planar3r.start_posture)
    loop = ClosedLoop(CartesianTask(planar3r, Circle.starting_at(start, 0.1, 5.0)),
                      NeuralAdaptiveController(), 1e-3)  # fmt: skip
    loop.reset(planar3r.start_posture)
    for call in (loop.save_weights, loop.load_weights):
        text = one_error(ConfigurationError, lambda call=call: call(f"{tmp_path}/w\x00.npz"))
        assert text.startswith("weights file: holds a control character"), text
    assert not any(tmp_path.iterdir())


def test_an_unknown_robot_s_long_name_is_cut():
    from nnac import Robot

    text = one_error(UnknownRobotError, lambda: Robot.load("r" * 250))
    assert "(250 characters); known robots: " in text and "r" * 201 not in text


class _NaNPath(Trajectory):
    """A user's trajectory of dimension 2 whose samples are NaN: refused once sampled."""

    dimension = 2

    def sample(self, times):
        position = np.full((np.size(times), 2), np.nan)
        return DesiredSamples(position, np.zeros_like(position), np.zeros_like(position))


# ------------------------------------------------ types at the API, and half-done changes


def _loop(robot):
    from nnac.control.controllers import NeuralAdaptiveController
    from nnac.control.loop import ClosedLoop
    from nnac.tasks.cartesian import CartesianTask
    from nnac.trajectories import Circle

    start = robot.position(robot.start_posture)
    loop = ClosedLoop(CartesianTask(robot, Circle.starting_at(start, 0.1, 5.0)),
                      NeuralAdaptiveController(), 1e-3)  # fmt: skip
    loop.reset(robot.start_posture)
    return loop


API = {
    "step with text": (SignalError, lambda loop, q: loop.step(np.array(["0.3", "0.9", "0.9"]), q)),
    "step with complex": (SignalError, lambda loop, q: loop.step(q + 0.1j, q)),
    "step with a long string": (SignalError, lambda loop, q: loop.step(LONG, q)),
    "reset over the budget": (ConfigurationError, lambda loop, q: loop.reset(q, horizon=1e12)),
    "reset with a q0 of objects": (ConfigurationError,
                                   lambda loop, q: loop.reset(np.array([LONG] * 3, dtype=object))),
    "set_trajectory of a name": (ConfigurationError, lambda loop, q: loop.set_trajectory(LONG)),
    "set_trajectory, NaN horizon": (ConfigurationError, lambda loop, q: loop.set_trajectory(
        loop.task.trajectory, horizon=float("nan"))),
    "move_to a NaN goal": (NnacError, lambda loop, q: loop.move_to([np.nan, 0.0], 1.0)),
    "move_to out of reach": (TrajectoryError, lambda loop, q: loop.move_to([5.0, 0.0], 1.0)),
    "set_trajectory of NaN samples": (TrajectoryError, lambda loop, q: loop.set_trajectory(
        _NaNPath())),
}  # fmt: skip


@pytest.mark.parametrize("case", list(API))
def test_a_bad_api_call_is_one_error_and_changes_nothing(case, planar3r):
    kind, call = API[case]
    loop, twin = _loop(planar3r), _loop(planar3r)
    q = planar3r.start_posture.copy()
    qd = np.zeros(3)
    loop.step(q, qd), twin.step(q, qd)
    one_error(kind, lambda: call(loop, qd))
    if not case.startswith("reset"):  # a refused change keeps the old path, bit for bit
        for _ in range(BLOCK + 10):  # past the next re-sampling of the path
            assert loop.step(q, qd).tobytes() == twin.step(q, qd).tobytes()
