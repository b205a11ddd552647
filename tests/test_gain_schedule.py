"""The h rows' K_v schedule (nnac.control.gain_schedule): the K_v each row takes, the gains that carry
it, the tuning that derives it, and a run that diverged without it."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest
from conftest import controller_task

import nnac
from nnac.control.controllers import (
    NetworkShape,
    NeuralAdaptiveController,
    NeuralGains,
    TaskSignals,
)
from nnac.control.stability import MARGINAL
from nnac.exceptions import ConfigurationError, NnacWarning, SignalError
from nnac.model.collection import random_arm_urdf
from nnac.model.obstacles import Obstacle

PERIOD = 1e-3
MOBILITY = np.array([[2.0, 0.5, 0.1], [0.5, 1.5, 0.2], [0.1, 0.2, 4.0]])  # 1/(kg·m²)


def _signals(jacobian: np.ndarray) -> TaskSignals:
    m, n = jacobian.shape
    return TaskSignals(
        np.zeros(n), np.array([0.1, -0.2, 0.3]), np.linspace(0.01, 0.04, m), jacobian,
        np.zeros(m), np.zeros(m), np.zeros(m),
    )  # fmt: skip


@pytest.mark.parametrize("backend", ["compiled", "numpy"])
def test_an_h_row_past_the_limit_takes_the_kv_that_puts_its_damping_there(backend):
    # With the weights at zero u = −(K_v + r) s row by row, r = K_θ θ_max = 1 the robust term, so
    # u shows the K_v the step used. Per h row a = J_i M⁻¹ J_iᵀ, and the limit L = 0.02/dt = 20 1/s:
    # row 2 alone would damp at (9 + 1) × 3.14 = 31.4 1/s, past L: K_v = L/a − r = 5.37; row 3 at
    # (9 + 1) × 0.5 = 5 1/s, within L: K_v = 9; row 4 at r·a = 1 × 25 = 25 1/s from the robust
    # term alone, past L: K_v = 0. The tool rows are far past L and never scheduled.
    gains = NeuralGains(kv=(900.0, 800.0), lam=(10.0, 8.0), h_kv=9.0, h_lam=7.0,
                        h_mobility=MOBILITY, h_rate_limit=0.02).with_gamma(0.0)  # fmt: skip
    jacobian = np.array([
        [3.0, 1.0, 0.0], [0.0, 2.0, 1.0], [1.0, 0.0, 0.5], [0.0, np.sqrt(0.5 / 1.5), 0.0],
        [0.0, 0.0, 2.5],
    ])  # fmt: skip
    a = np.array([row @ MOBILITY @ row for row in jacobian])  # J_i M⁻¹ J_iᵀ
    robust = gains.k_theta * gains.theta_max  # ‖θ̂‖ = 0
    limit = 0.02 / PERIOD
    assert (9.0 + robust) * a[3] < limit < (9.0 + robust) * a[2] and limit < robust * a[4]
    expected = np.array([900.0, 800.0, limit / a[2] - robust, 9.0, 0.0])
    controller = NeuralAdaptiveController(gains, NetworkShape(init_range=0.0), backend)
    m = 5
    controller.reset(controller_task(3, m, 2), PERIOD)
    controller.compute(_signals(jacobian))
    _, s, u = np.split(controller.diagnostic_vector[: 3 * m], 3)
    np.testing.assert_allclose(u, -(expected + robust) * s, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(controller.kv, expected, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose((expected[2] + robust) * a[2], limit, rtol=1e-13)  # its damping
    assert controller.diagnostic_fields()["h_kv_share"] == 3
    np.testing.assert_allclose(
        controller.diagnostic_vector[3 * m + 1 :], [expected[2] / 9.0, 1.0, 0.0], atol=1e-13
    )
    np.testing.assert_allclose(
        controller.feedback_damping(), expected + robust, rtol=1e-13
    )  # what the stability diagnostics read


@pytest.mark.parametrize("backend", ["compiled", "numpy"])
def test_the_robust_term_counts_the_weights_norm_of_this_step(backend):
    # Weights that are not zero (frozen: Γ = 0), so r = K_θ(‖θ̂‖ + θ_max) is not K_θ θ_max.
    gains = NeuralGains(h_kv=9.0, h_mobility=MOBILITY, h_rate_limit=0.02).with_gamma(0.0)
    controller = NeuralAdaptiveController(gains, NetworkShape(init_range=0.8, seed=3), backend)
    controller.reset(controller_task(3, 3, 2), PERIOD)
    norm = float(np.linalg.norm(controller.weights.theta))
    assert norm > 1.0
    stiff = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.5]])
    robust = gains.k_theta * (norm + gains.theta_max)
    expected = 0.02 / PERIOD / (stiff[2] @ MOBILITY @ stiff[2]) - robust
    controller.compute(_signals(stiff))
    np.testing.assert_allclose(controller.kv, [20.0, 20.0, expected], rtol=1e-12)


def test_a_refused_step_leaves_the_scheduled_kv_as_the_last_step_took_it_on_both_backends():
    gains = NeuralGains(h_kv=9.0, h_mobility=MOBILITY, h_rate_limit=0.02).with_gamma(0.0)
    stiff = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.5]])  # row 3: a = 3.14
    robust = gains.k_theta * gains.theta_max
    scheduled = 0.02 / PERIOD / (stiff[2] @ MOBILITY @ stiff[2]) - robust
    controllers = []
    for backend in ("compiled", "numpy"):
        controller = NeuralAdaptiveController(gains, NetworkShape(init_range=0.0), backend)
        controller.reset(controller_task(3, 3, 2), PERIOD)
        controller.compute(_signals(stiff))
        np.testing.assert_allclose(controller.kv, [20.0, 20.0, scheduled], rtol=1e-13)
        calm = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.1]])
        for name, bad in (("x", _signals(calm)._replace(x=np.array([np.nan, 0.0, 0.0]))),
                          ("jacobian", _signals(stiff * np.array([1.0, np.nan, 1.0])))):  # fmt: skip
            with pytest.raises(SignalError, match=name):
                controller.compute(bad)
            np.testing.assert_allclose(controller.kv, [20.0, 20.0, scheduled], rtol=1e-13)
            np.testing.assert_allclose(controller.diagnostic_vector[-1], scheduled / 9.0)
        controllers.append(controller)
    np.testing.assert_array_equal(*(c.feedback_damping() for c in controllers))
    for controller in controllers:  # within the limit again: the derived K_v
        controller.compute(_signals(np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.1]])))
        np.testing.assert_array_equal(controller.kv, [20.0, 20.0, 9.0])


def test_without_h_mobility_nothing_is_scheduled():
    gains = NeuralGains(h_kv=9.0).with_gamma(0.0)  # the paper's: no schedule
    controller = NeuralAdaptiveController(gains, NetworkShape(init_range=0.0))
    controller.reset(controller_task(3, 3, 2), PERIOD)
    controller.compute(_signals(100.0 * np.eye(3)))
    np.testing.assert_array_equal(controller.kv, [20.0, 20.0, 9.0])
    assert "h_kv_share" not in controller.diagnostic_fields()
    assert controller.diagnostic_vector.size == 3 * 3 + 1
    assert "h_mobility" not in gains.to_dict() and "h_rate_limit" not in gains.to_dict()
    limited = NeuralGains(h_rate_limit=0.5)  # kept where it is not the default
    assert NeuralGains(**limited.to_dict()) == limited


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"h_rate_limit": 2.0}, r"h_rate_limit: must be a λ·dt in \(0, 2\), got 2"),
        ({"h_rate_limit": 0.0}, "h_rate_limit: must be > 0"),
        ({"h_rate_limit": True}, "h_rate_limit: must be a number"),
        ({"h_mobility": [[1.0, 2.0], [3.0]]}, r"h_mobility: must be a square \(n, n\) matrix"),
        ({"h_mobility": "M"}, r"h_mobility: must be a square \(n, n\) matrix"),
        ({"h_mobility": [[np.inf]]}, "finite numbers"),
        ({"h_mobility": [[True]]}, r"square \(n, n\) matrix of finite numbers"),
        ({"h_mobility": [[1.0, 0.3], [0.0, 1.0]]}, "symmetric positive definite"),
        ({"h_mobility": [[1.0, 2.0], [2.0, 1.0]]}, "symmetric positive definite"),
    ],
)
def test_a_bad_schedule_is_refused_in_one_line(changes, message):
    with pytest.raises(ConfigurationError, match=message) as error:
        NeuralGains(**changes)
    assert "\n" not in str(error.value)


def test_the_schedule_survives_the_gains_dict_and_must_fit_the_arm():
    gains = NeuralGains(h_mobility=MOBILITY.tolist(), h_rate_limit=0.3)
    again = NeuralGains(**gains.to_dict())  # as a log or a weights file reads it back
    assert again == gains and isinstance(again.h_mobility, tuple)
    controller = NeuralAdaptiveController(gains)
    with pytest.raises(ConfigurationError, match="h_mobility: is 3×3 but the arm has 7 joints"):
        controller.reset(controller_task(7, 4, 3), PERIOD)


def test_tuned_strategy_2_gains_carry_the_start_inverse_inertia_and_leave_the_start_alone():
    prepared = nnac.scenario_for("panda").prepare()
    robot, q0, gains = prepared.robot, prepared.q0, prepared.controller.gains
    model = robot.ground_truth.model
    inverse = pin.computeMinverse(model, model.createData(), q0)  # not M(q₀) inverted
    inverse = np.triu(inverse) + np.triu(inverse, 1).T
    np.testing.assert_allclose(np.array(gains.h_mobility), inverse, rtol=1e-10, atol=1e-12)
    assert gains.h_rate_limit == MARGINAL  # λ·dt = 1, where the loop is warned about
    task = prepared.task
    task.reset(q0)
    _, jacobian = task.measure(q0)
    kv, _ = gains.rows(robot.m, task.dimension - robot.m)
    rows = jacobian[robot.m :]
    robust = gains.k_theta * (prepared.controller.weights.norm() + gains.theta_max)
    inverse_inertia = np.einsum("ij,jk,ik->i", rows, inverse, rows)
    rates = (kv[robot.m :] + robust) * inverse_inertia * prepared.scenario.period
    assert rates.max() <= gains.h_rate_limit  # no h row starts scheduled
    with pytest.warns(NnacWarning, match="strategy 1 leaves the self-motion"):
        cartesian = replace(nnac.scenario_for("panda"), strategy={"kind": "cartesian"}).prepare()
    assert cartesian.controller.gains.h_mobility is None


def test_a_run_that_diverged_with_the_start_gains_holds_its_tool_and_clearance(tmp_path):
    # A random 7-joint arm whose self-motion swings a link fast toward a sphere: the barrier's
    # curvature raises J_h until, with the K_v derived at the start, λ·dt passes 2.
    urdf = tmp_path / "random301.urdf"
    urdf.write_text(random_arm_urdf(301, 7), encoding="utf-8")
    base = nnac.scenario_for(str(urdf))
    scenario = replace(
        base,
        strategy={**base.strategy, "kind": "augmented", "criterion": "rest_posture+clearance"},
        obstacles=(Obstacle("sphere", (0.135, 0.662, -0.259), radius=0.05, name="ball"),),
    )
    prepared = scenario.prepare()
    log = prepared.run()
    assert log.status == "complete" and log.rms_error(5.0) < 5e-3
    assert log.clearance.min() > 0.02
    assert log.diagnostics["h_kv_share"].min() < 0.5  # it was the schedule that held it
    held = prepared.controller
    unscheduled = NeuralAdaptiveController(replace(held.gains, h_mobility=None), held.shape)
    with pytest.raises(nnac.exceptions.SimulationDivergedError):
        replace(prepared, controller=unscheduled).run()
