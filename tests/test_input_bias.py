"""The networks' input bias: a constant 1 ending z and ż, on exactly where the gains are derived.

The paper's networks have no thresholds: at z = 0 every hidden unit is tanh(0) = 0, so M̂*, Ĉ*
and Ĥ* are zero whatever the weights, and near z = 0 they can hold only what grows with q. An arm
whose derived start posture puts its joints near zero then cannot learn its gravity.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from nnac import ClosedLoop, ConfigurationError
from nnac.app.arguments import scenario_from_args
from nnac.app.cli import _parser
from nnac.control import networks
from nnac.control.controllers import NetworkShape, NeuralAdaptiveController
from nnac.control.weights_file import write_weights
from nnac.model.collection import random_arm_urdf
from nnac.setup.overrides import apply_overrides
from nnac.setup.presets import scenario_for
from nnac.setup.scenario import Scenario, default_scenario
from nnac.setup.scenario_file import scenario_from_table
from nnac.tasks.cartesian import CartesianTask
from nnac.trajectories import Circle

N, M = 3, 2


def _random_weights(shape: NetworkShape, rng) -> networks.NetworkWeights:
    weights = networks.NetworkWeights(N, M, shape)
    weights.theta[:] = rng.normal(size=weights.theta.size)
    return weights


def test_without_a_bias_the_networks_output_nothing_at_zero_and_with_one_they_can(rng):
    zero = np.zeros(N)
    paper = networks.evaluate(_random_weights(NetworkShape(), rng), zero, zero)
    for output in (paper.inertia, paper.coriolis, paper.bias):
        np.testing.assert_array_equal(output, 0.0)
    biased = networks.evaluate(_random_weights(NetworkShape(input_bias=True), rng), zero, zero)
    for output in (biased.inertia, biased.coriolis, biased.bias):
        assert np.all(np.abs(output) > 1e-6)


def test_the_bias_adds_one_first_layer_row_per_network():
    plain = networks.weight_shapes(N, M, NetworkShape())
    biased = networks.weight_shapes(N, M, NetworkShape(input_bias=True))
    assert plain["m_hidden"][1] == N and biased["m_hidden"][1] == N + 1
    for name in ("c_hidden", "h_hidden"):
        assert plain[name][1] == 2 * N and biased[name][1] == 2 * N + 1
    for name in ("m_output", "c_output", "h_output"):
        assert plain[name] == biased[name]


def test_auto_turns_it_on_exactly_where_the_gains_are_derived():
    paper = default_scenario()
    assert paper.gain_mode == "paper" and not paper.network_shape().input_bias
    derived = apply_overrides(paper, {"controller": {"gains": "auto"}})
    assert derived.network_shape().input_bias
    panda = scenario_for("panda")
    assert panda.gain_mode == "auto" and panda.network_shape().input_bias
    assert (
        not apply_overrides(panda, {"controller": {"input_bias": False}}).network_shape().input_bias
    )
    assert apply_overrides(paper, {"controller": {"input_bias": True}}).network_shape().input_bias
    assert panda.controller().shape.input_bias  # what the prepared controller gets


@pytest.mark.parametrize(("flag", "expected"), [("on", True), ("off", False), ("auto", False)])
def test_the_command_line_sets_it(flag, expected):
    args = _parser().parse_args(["run", "--input-bias", flag])
    assert scenario_from_args(args).network_shape().input_bias is expected


@pytest.mark.parametrize("value", ["yes", 1, 0.0, None])
def test_anything_but_true_false_or_auto_is_refused(value):
    with pytest.raises(ConfigurationError, match="input_bias"):
        if value is None:
            NetworkShape(input_bias="yes")
        else:
            scenario_from_table({"controller": {"input_bias": value}})
    with pytest.raises(ConfigurationError, match="input_bias"):
        Scenario(input_bias="sometimes").network_shape()


def _loop(robot, shape: NetworkShape) -> ClosedLoop:
    task = CartesianTask(robot, Circle.starting_at(robot.position(robot.start_posture), 0.1, 5.0))
    loop = ClosedLoop(task, NeuralAdaptiveController(shape=shape), 1e-3)
    loop.reset(robot.start_posture)
    return loop


def test_weights_learnt_with_a_bias_do_not_load_without_one(planar3r, tmp_path):
    path = _loop(planar3r, NetworkShape(input_bias=True)).save_weights(tmp_path / "w")
    with pytest.raises(ConfigurationError, match="holds controller"):
        _loop(planar3r, NetworkShape()).load_weights(path)
    _loop(planar3r, NetworkShape(input_bias=True)).load_weights(path)


def test_a_weights_file_written_before_the_bias_existed_still_loads(planar3r, tmp_path):
    loop = _loop(planar3r, NetworkShape())
    shape = {"hidden_m": 5, "hidden_c": 5, "hidden_h": 5, "seed": 0, "init_range": 1.0}
    description = {
        "controller": {"kind": "neural_adaptive", "shape": shape},
        "joint_names": list(planar3r.joint_names),
        "task_rows": [2, 2],
    }
    path = write_weights(tmp_path / "old", loop.controller.state() + 0.5, description)
    loop.load_weights(path)
    np.testing.assert_array_equal(loop.controller.state(), np.load(path)["state"])


def test_an_arm_started_with_its_joints_near_zero_learns_its_gravity_with_the_bias(tmp_path):
    """A 3-joint random arm whose derived start posture puts two joints at 0: the paper's networks
    settle with an error many times the biased ones' (measured 12.5 mm against 1.0 mm)."""
    urdf = tmp_path / "random37.urdf"
    urdf.write_text(random_arm_urdf(37), encoding="utf-8")
    base = apply_overrides(scenario_for(str(urdf)), {"robot": {"tool": "tool", "axes": "xyz"}})
    biased, plain = (base.run(), replace(base, input_bias=False).run())
    assert biased.metadata["controller"]["shape"]["input_bias"] is True
    assert biased.status == "complete" and biased.rms_error() < 0.005
    assert plain.rms_error() > 4 * biased.rms_error()
