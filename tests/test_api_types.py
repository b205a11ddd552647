"""Types at the public entry points: real floating-point arrays of the right shape, or an error naming
the argument; sizes over a stated budget refused before allocating; malformed weight files one
NnacError; and a refused set_trajectory or move_to that changes nothing, bit for bit."""

from __future__ import annotations

import io
import json
import tracemalloc
import warnings
import zipfile

import numpy as np
import pytest

from nnac.checks import finite_number, positive, real_floats, real_vector
from nnac.control.controllers import NeuralAdaptiveController
from nnac.control.loop import BLOCK, SAMPLE_BUDGET, ClosedLoop
from nnac.exceptions import (
    ConfigurationError,
    NnacError,
    ShapeError,
    SignalError,
    TrajectoryError,
    WeightsMismatchError,
)
from nnac.model.robot import Robot
from nnac.setup.criterion_check import check_criterion
from nnac.setup.preparation import prepare
from nnac.setup.scenario import Scenario
from nnac.tasks.augmented import AugmentedTask
from nnac.tasks.cartesian import CartesianTask
from nnac.tasks.criteria import JointDisplacement, RedundancyCriterion
from nnac.trajectories import Circle, DesiredSamples, MinimumJerkLine, Trajectory

#: What no entry point may convert silently, each with the words of its refusal.
NOT_REAL = {
    "strings": (np.array(["0.3", "0.9", "0.9"]), "text"),
    "a list of strings": (["0.3", "0.9", "0.9"], "text"),
    "complex": (np.array([0.3 + 0.1j, 0.9, 0.9]), "complex numbers"),
    "complex, no imaginary part": (np.array([0.3, 0.9, 0.9], dtype=complex), "complex numbers"),
    "bools": (np.array([True, False, True]), "bools"),
    "a bool among floats": ([True, 0.9, 0.9], "holds a bool"),
    "objects": (np.array([0.3, 0.9, 0.9], dtype=object), "objects"),
    "ragged": ([0.3, [0.9, 0.9]], "is not an array of numbers"),
    "a string": ("0.3 0.9 0.9", "is not an array of numbers"),
    "None": (None, "objects"),
}


def _loop(robot) -> ClosedLoop:
    start = robot.position(robot.start_posture)
    loop = ClosedLoop(CartesianTask(robot, Circle.starting_at(start, 0.1, 5.0)),
                      NeuralAdaptiveController(), 1e-3)  # fmt: skip
    loop.reset(robot.start_posture)
    return loop


@pytest.mark.parametrize("kind", list(NOT_REAL))
def test_step_refuses_a_state_that_is_not_real_numbers(planar3r, kind):
    loop = _loop(planar3r)
    value, words = NOT_REAL[kind]
    good = planar3r.start_posture
    for q, qd, name in ((value, np.zeros(3), "q"), (good, value, "qd")):
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # no ComplexWarning: nothing is converted
            with pytest.raises(SignalError) as caught:
                loop.step(q, qd)
        assert caught.value.signal == name and words in str(caught.value)
        assert str(caught.value).startswith(f"signal {name}: ")
        assert loop.steps == 0  # nothing computed, the loop's time unchanged


def test_step_takes_ints_and_other_floats(planar3r):
    loop = _loop(planar3r)
    q = planar3r.start_posture
    tau = loop.step(q.astype(np.float32), [0, 0, 0])
    assert tau.dtype == np.float64 and tau.shape == (3,) and loop.steps == 1


@pytest.mark.parametrize("kind", list(NOT_REAL))
def test_q0_and_configurations_refuse_what_is_not_real_numbers(planar3r, kind):
    value, words = NOT_REAL[kind]
    loop = ClosedLoop(_loop(planar3r).task, NeuralAdaptiveController(), 1e-3)
    with pytest.raises(ConfigurationError, match=r"^q0: ") as caught:
        loop.reset(value)
    assert words in str(caught.value)
    if value is not None:  # (no start posture: the robot chooses one)
        with pytest.raises(ConfigurationError, match=r"^start_posture: "):
            Robot(planar3r.urdf_path, "tool", "xz", start_posture=value)
    with pytest.raises(ConfigurationError, match=r"^q: "):
        planar3r.check_configuration(value)


def test_a_scalar_q0_is_a_shape_error(planar3r):
    with pytest.raises(ShapeError, match=r"q0: expected shape \(3,\), got \(\)"):
        _loop(planar3r).reset(0.5)


@pytest.mark.parametrize(
    "horizon", [1e12, float("nan"), float("inf"), -1.0, 0.0, "3", True, [1.0], 1 + 0j, None]
)
def test_a_reset_horizon_is_a_number_within_the_budget(planar3r, horizon):
    loop = _loop(planar3r)
    if horizon is None:
        loop.reset(planar3r.start_posture, horizon=horizon)  # the default: BLOCK steps
        return
    for _ in range(3):
        loop.step(planar3r.start_posture, np.zeros(3))
    tracemalloc.start()
    try:
        with pytest.raises(ConfigurationError, match=r"^horizon: ") as caught:
            loop.reset(planar3r.start_posture, horizon=horizon)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 2**20  # refused before anything is sampled
    assert loop.steps == 3  # and before anything is reset
    if horizon == 1e12:
        assert f"over the budget of {SAMPLE_BUDGET / 2**30:g} GiB" in str(caught.value)
        assert "sample_budget" in str(caught.value)


def test_the_budget_is_the_loop_s_and_a_simulation_gives_its_log_s(planar3r):
    loop = _loop(planar3r)
    small = ClosedLoop(loop.task, NeuralAdaptiveController(), 1e-3, sample_budget=1e4)
    with pytest.raises(ConfigurationError, match=r"over the budget of 9.31e-06 GiB"):
        small.reset(planar3r.start_posture, horizon=1.0)
    small.reset(planar3r.start_posture, horizon=0.1)  # 101 steps × 2 rows × 24 bytes fit
    with pytest.raises(ConfigurationError, match="sample_budget"):
        ClosedLoop(loop.task, NeuralAdaptiveController(), 1e-3, sample_budget="1e9")


class _Samples(Trajectory):
    """A user's trajectory of dimension 2 that samples as ``make(times)`` says."""

    dimension = 2

    def __init__(self, make):
        self.make = make

    def sample(self, times):
        return self.make(np.asarray(times))


def _line(robot, offset=(0.0, 0.02)) -> MinimumJerkLine:
    start = robot.position(robot.start_posture)
    return MinimumJerkLine(start, start + np.array(offset), 1.0)


def _nan(times):
    position = np.full((times.size, 2), 0.5)
    position[times.size // 2] = np.nan
    return DesiredSamples(position, np.zeros_like(position), np.zeros_like(position))


def _strings(times):
    position = np.full((times.size, 2), "0.5")
    return DesiredSamples(position, np.zeros((times.size, 2)), np.zeros((times.size, 2)))


def _complex(times):
    position = np.full((times.size, 2), 0.5 + 0j)
    return DesiredSamples(position, np.zeros((times.size, 2)), np.zeros((times.size, 2)))


def _raises(times):
    raise ValueError("a bug in the user's sample")


#: set_trajectory's refusals: the call (given the loop and the robot), the error, its words.
REFUSED = {
    "a string": (lambda loop, robot: loop.set_trajectory("circle"), ConfigurationError,
                 "trajectory: must be a nnac.trajectories.Trajectory (Circle, MinimumJerkLine"),
    "a dict": (lambda loop, robot: loop.set_trajectory({"kind": "circle"}), ConfigurationError,
               "must be a nnac.trajectories.Trajectory"),
    "a NaN horizon": (lambda loop, robot: loop.set_trajectory(_line(robot), horizon=float("nan")),
                      ConfigurationError, "horizon: must be > 0 s"),
    "a string horizon": (lambda loop, robot: loop.set_trajectory(_line(robot), horizon="2"),
                         ConfigurationError, "horizon: must be a number > 0"),
    "a horizon over the budget": (
        lambda loop, robot: loop.set_trajectory(_line(robot), horizon=1e12), ConfigurationError,
        "GiB, over the budget"),
    "another dimension": (
        lambda loop, robot: loop.set_trajectory(MinimumJerkLine([0.5] * 3, [0.6] * 3, 1.0)),
        ConfigurationError, "has 3 coordinates but the task 'xz' takes 2"),
    "NaN samples": (lambda loop, robot: loop.set_trajectory(_Samples(_nan)), TrajectoryError,
                    "the desired position is not finite at t = 0.5 s"),
    "NaN beyond the default block": (
        lambda loop, robot: loop.set_trajectory(_Samples(_nan), horizon=5.0), TrajectoryError,
        "the desired position is not finite at t = 2.5 s"),
    "string samples": (lambda loop, robot: loop.set_trajectory(_Samples(_strings)),
                       ConfigurationError, "trajectory position: is not an array of numbers"),
    "complex samples": (lambda loop, robot: loop.set_trajectory(_Samples(_complex)),
                        ConfigurationError, "is not an array of real numbers (complex"),
    "samples of another shape": (
        lambda loop, robot: loop.set_trajectory(
            _Samples(lambda t: DesiredSamples(*(np.zeros((t.size, 3)),) * 3))),
        ShapeError, "trajectory position: expected shape"),
    "not three arrays": (
        lambda loop, robot: loop.set_trajectory(_Samples(lambda t: np.zeros((t.size, 2)))),
        ConfigurationError, "sample(times) must give DesiredSamples"),
    "a sample that raises": (lambda loop, robot: loop.set_trajectory(_Samples(_raises)),
                             ConfigurationError,
                             "_Samples.sample raised ValueError: a bug in the user's sample"),
    "out of reach": (lambda loop, robot: loop.set_trajectory(_line(robot, (5.0, 0.0))),
                     TrajectoryError, "beyond the reach"),
    "a goal of strings": (lambda loop, robot: loop.move_to(["0.9", "0.1"], 1.0),
                          ConfigurationError, "goal: is not an array of numbers (text"),
    "a complex goal": (lambda loop, robot: loop.move_to(np.array([0.9, 0.1j]), 1.0),
                       ConfigurationError, "goal: is not an array of real numbers"),
    "a goal of another length": (lambda loop, robot: loop.move_to([0.9, 0.1, 0.0], 1.0),
                                 ShapeError, r"goal: expected shape (2,), got (3,)"),
    "a goal out of reach": (lambda loop, robot: loop.move_to([5.0, 0.0], 1.0), TrajectoryError,
                            "beyond the reach"),
    "a NaN duration": (lambda loop, robot: loop.move_to([0.9, 0.1], float("nan")),
                       ConfigurationError, "horizon: must be > 0 s"),
    "a bool duration": (lambda loop, robot: loop.move_to([0.9, 0.1], True), ConfigurationError,
                        "horizon: must be a number > 0"),
    "a duration over the budget": (lambda loop, robot: loop.move_to([0.9, 0.1], 1e12),
                                   ConfigurationError, "over the budget"),
}  # fmt: skip


def test_every_refusal_of_a_new_path_leaves_the_old_one_bit_for_bit(planar3r):
    """One loop meets every refused call; another, built alike, meets none. Their next 2 500
    steps (across two re-samplings of the old path) give the same desired points, bit for bit."""
    tried, untouched = _loop(planar3r), _loop(planar3r)
    q, qd = planar3r.start_posture, np.zeros(3)
    for _ in range(BLOCK - 7):  # the refusals come a few steps before a block's end
        assert np.array_equal(tried.step(q, qd), untouched.step(q, qd))
    for name, (call, kind, words) in REFUSED.items():
        with pytest.raises(kind) as caught:
            call(tried, planar3r)
        text = str(caught.value)
        assert words in text and "\n" not in text and len(text) < 800, (name, text)
    for _ in range(2500):
        tau_tried, tau_untouched = tried.step(q, qd), untouched.step(q, qd)
        for a, b in zip(tried.signals[4:], untouched.signals[4:]):  # x_d, ẋ_d, ẍ_d
            assert a.tobytes() == b.tobytes()
        assert tau_tried.tobytes() == tau_untouched.tobytes()


def _augmented(robot) -> ClosedLoop:
    start = robot.position(robot.start_posture)
    task = AugmentedTask(CartesianTask(robot, Circle.starting_at(start, 0.1, 5.0)),
                         JointDisplacement())  # fmt: skip
    loop = ClosedLoop(task, NeuralAdaptiveController(), 1e-3)
    loop.reset(robot.start_posture)
    return loop


@pytest.mark.parametrize("build", [_loop, _augmented], ids=["strategy-1", "strategy-2"])
@pytest.mark.parametrize("name", list(REFUSED))
def test_each_refusal_alone_keeps_the_old_path(planar3r, name, build):
    call, kind, words = REFUSED[name]
    tried, untouched = build(planar3r), build(planar3r)
    q, qd = planar3r.start_posture, np.zeros(3)
    for _ in range(5):
        tried.step(q, qd), untouched.step(q, qd)
    trajectory = tried.task.trajectory
    with pytest.raises(kind, match=None) as caught:
        call(tried, planar3r)
    assert words in str(caught.value)
    assert tried.task.trajectory is trajectory
    for _ in range(BLOCK + 10):
        tried.step(q, qd), untouched.step(q, qd)
        assert tried.signals.xd.tobytes() == untouched.signals.xd.tobytes()


def test_an_accepted_path_replaces_the_old_one(planar3r):
    loop = _loop(planar3r)
    q, qd = planar3r.start_posture, np.zeros(3)
    loop.step(q, qd)
    line = _line(planar3r)
    loop.set_trajectory(line, horizon=2.0)
    loop.step(q, qd)
    assert loop.task.trajectory is line
    assert np.array_equal(loop.signals.xd, line.at(0.0).position)
    goal = line.at(1.0).position + np.array([0.01, 0.0])
    loop.move_to(goal, 0.5)
    for _ in range(600):
        loop.step(q, qd)
    assert np.array_equal(loop.signals.xd, goal)


# ------------------------------------------------------------------ weight files


def _saved(loop, tmp_path):
    return loop.save_weights(tmp_path / "w")


def _rewrite(path, **members):
    """The weights file at ``path`` with ``members`` (name → bytes of a .npy, or an array)."""
    with np.load(path) as data:
        arrays = {name: data[name] for name in data.files}
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        for name, value in {**arrays, **members}.items():
            if value is None:
                continue
            if isinstance(value, bytes):
                archive.writestr(f"{name}.npy", value)
            else:
                member = io.BytesIO()
                np.save(member, value)
                archive.writestr(f"{name}.npy", member.getvalue())
    path.write_bytes(buffer.getvalue())
    return path


def _huge_header() -> bytes:
    """A .npy whose header claims 2^40 float64 entries (8 TiB), followed by 8 bytes."""
    member = io.BytesIO()
    header = {"descr": "<f8", "fortran_order": False, "shape": (2**40,)}
    np.lib.format.write_array_header_1_0(member, header)
    return member.getvalue() + bytes(8)


def _description(**changes) -> np.ndarray:
    return np.array(json.dumps(changes))


WEIGHTS = {
    "a JSON list": (lambda p: _rewrite(p, description=np.array("[1, 2]")), NnacError,
                    "its description is a JSON list, not an object"),
    "a JSON number": (lambda p: _rewrite(p, description=np.array("5")), NnacError,
                      "its description is a JSON int"),
    "no keys": (lambda p: _rewrite(p, description=_description()), NnacError,
                "its description has no controller, joint_names, task_rows"),
    "not JSON": (lambda p: _rewrite(p, description=np.array("{nope")), NnacError,
                 "not an nnac weights file (JSONDecodeError)"),
    "a description of numbers": (lambda p: _rewrite(p, description=np.arange(3)), NnacError,
                                 "its description is a int64 array"),
    "no description": (lambda p: _rewrite(p, description=None), NnacError, "(no description)"),
    "no state": (lambda p: _rewrite(p, state=None), NnacError, "(no state)"),
    "a state of strings": (lambda p: _rewrite(p, state=np.array(["0.1"] * 4)), NnacError,
                           "its state is a <U3 array"),
    "a complex state": (lambda p: _rewrite(p, state=np.zeros(4, dtype=complex)), NnacError,
                        "its state is a complex128 array"),
    "a 2-D state": (lambda p: _rewrite(p, state=np.zeros((2, 2))), NnacError,
                    "of shape (2, 2)"),
    "a state claiming 8 TiB": (lambda p: _rewrite(p, state=_huge_header()), NnacError,
                               f"of at most {2**30} bytes"),
    "joint names of the wrong type": (
        lambda p: _rewrite(p, description=_description(controller={}, joint_names=5,
                                                       task_rows=[2, 2])),
        WeightsMismatchError, "holds controller {}"),
    "not a zip": (lambda p: p.write_bytes(b"\x00" * 64) and p, NnacError,
                  "not an nnac weights file"),
}  # fmt: skip


@pytest.mark.parametrize("kind", list(WEIGHTS))
def test_a_malformed_weights_file_is_one_nnac_error(planar3r, tmp_path, kind):
    loop = _loop(planar3r)
    path = _saved(loop, tmp_path)
    change, error, words = WEIGHTS[kind]
    change(path)
    before = loop.controller.state().copy()
    tracemalloc.start()
    try:
        with pytest.raises(error) as caught:
            loop.load_weights(path)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    text = str(caught.value)
    assert words in text and "\n" not in text and len(text) < 800, text
    assert text.startswith(str(path)) or isinstance(caught.value, WeightsMismatchError)
    assert np.array_equal(loop.controller.state(), before)
    assert peak < 2**24


def test_load_weights_takes_a_path(planar3r, tmp_path):
    loop = _loop(planar3r)
    with pytest.raises(ConfigurationError, match=r"^weights file: must be a path, got 12"):
        loop.load_weights(12)
    loop.load_weights(str(_saved(loop, tmp_path)))  # a str or a Path


# ------------------------------------------------------------------ the other doors


def test_robot_settings_are_real_numbers(planar3r):
    urdf = planar3r.urdf_path
    with pytest.raises(ConfigurationError, match=r"^coulomb_smoothing: must be a number > 0"):
        Robot(urdf, "tool", "xz", coulomb_smoothing="0.1")
    with pytest.raises(ConfigurationError, match=r"^coulomb_smoothing: must be > 0"):
        Robot(urdf, "tool", "xz", coulomb_smoothing=float("nan"))
    joint = planar3r.joint_names[-1]
    for value, words in (("0.3", "must be a number"), (True, "must be a number"),
                         (float("nan"), "must be a finite number"), (1j, "must be a number")):  # fmt: skip
        with pytest.raises(ConfigurationError, match=rf"^locked_joints\['{joint}'\]: {words}"):
            Robot(urdf, "tool", "xz", locked_joints={joint: value})


def test_prepare_takes_a_scenario_and_a_robot(planar3r):
    with pytest.raises(ConfigurationError, match=r"^robot: must be a nnac.Robot, got 'planar3r'"):
        prepare(Scenario(), "planar3r")
    with pytest.raises(ConfigurationError, match=r"^scenario: must be a nnac.Scenario"):
        prepare({"robot": "planar3r"}, planar3r)
    with pytest.raises(ConfigurationError, match=r"^q0: is not an array of numbers \(text"):
        prepare(Scenario(q0=np.array(["0.3", "0.9", "0.9"])), planar3r)
    with pytest.raises(ConfigurationError, match=r"^q0: is not an array of real numbers"):
        prepare(Scenario(q0=np.array([0.3, 0.9, 0.9], dtype=complex)), planar3r)


class _Criterion(RedundancyCriterion):
    """½‖q‖², its gradient given as ``gradient_of(q)`` says."""

    def __init__(self, gradient_of):
        self.gradient_of = gradient_of

    def value(self, q):
        return 0.5 * float(q @ q)

    def gradient(self, q):
        return self.gradient_of(q)


@pytest.mark.parametrize(
    ("gradient_of", "words"),
    [
        (lambda q: q.astype(str), "gradient(q) must be an array of real numbers; it is not an "
                                  "array of numbers (text"),
        (lambda q: q.astype(complex), "is not an array of real numbers (complex"),
        (lambda q: [True] * q.size, "(bools, dtype bool)"),
        (lambda q: [True, *q[1:]], "holds a bool"),
        (lambda q: np.array(list(q), dtype=object), "(objects"),
    ],
)  # fmt: skip
def test_a_criterion_s_gradient_is_real_numbers(planar3r, gradient_of, words):
    with pytest.raises(ConfigurationError) as caught:
        check_criterion(_Criterion(gradient_of), planar3r.start_posture, planar3r.joint_names)
    assert words in str(caught.value)


def test_a_criterion_with_a_real_gradient_passes(planar3r):
    check_criterion(_Criterion(lambda q: q.copy()), planar3r.start_posture, planar3r.joint_names)


@pytest.mark.parametrize(
    "build",
    [
        lambda: Circle(["0.9", "0.0"], 0.1, 5.0),
        lambda: Circle([0.9, 0.0j], 0.1, 5.0),
        lambda: MinimumJerkLine([0.9, True], [0.9, 0.1], 1.0),
        lambda: MinimumJerkLine([0.9, 0.0], [0.9, 0.1], "1.0"),
    ],
)
def test_trajectories_take_real_numbers(build):
    with pytest.raises(ConfigurationError):
        build()


def test_the_shared_checks():
    assert real_floats([1, 2], "a").dtype == np.float64
    assert real_floats(np.float32(2.5), "a").shape == ()
    assert real_vector(3, "a").tolist() == [3.0]
    with pytest.raises(ShapeError, match=r"a: expected shape \(2,\), got \(3,\)"):
        real_vector([1, 2, 3], "a", 2)
    with pytest.raises(SignalError, match="signal b: is not an array of numbers"):
        real_floats("1", "b", SignalError)
    for bad in ("3", True, np.bool_(True), 1j, [3.0], np.array(3.0), None):
        with pytest.raises(ConfigurationError, match="must be a number"):
            positive(bad, "c", "s")
        with pytest.raises(ConfigurationError, match="must be a number"):
            finite_number(bad, "c")
    assert positive(np.float32(2.0), "c", "s") == 2.0 and positive(3, "c", "s") == 3.0
