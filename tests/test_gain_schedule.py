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
from nnac.control.gain_schedule import FLOOR_SLACK
from nnac.control.stability import MARGINAL
from nnac.exceptions import ConfigurationError, NnacWarning, SignalError
from nnac.model.collection import random_arm_urdf
from nnac.model.obstacles import Obstacle
from nnac.tasks.criteria import Clearance

PERIOD = 1e-3
MOBILITY = np.array([[2.0, 0.5, 0.1], [0.5, 1.5, 0.2], [0.1, 0.2, 4.0]])  # 1/(kg·m²)


def _signals(jacobian: np.ndarray) -> TaskSignals:
    m, n = jacobian.shape
    return TaskSignals(
        np.zeros(n), np.array([0.1, -0.2, 0.3]), np.linspace(0.01, 0.04, m), jacobian,
        np.zeros(m), np.zeros(m), np.zeros(m),
    )  # fmt: skip


def _block_rate(kv, jacobian, tool_rows, mobility, robust):
    """λ_max of D^½ J_h M₀⁻¹ J_hᵀ D^½, D = K_v + r on the h rows, by numpy's eigvalsh."""
    rows = jacobian[tool_rows:]
    root = np.sqrt(np.asarray(kv)[tool_rows:] + robust)
    return np.linalg.eigvalsh(root[:, None] * (rows @ mobility @ rows.T) * root[None, :])[-1]


@pytest.mark.parametrize("backend", ["compiled", "numpy"])
def test_an_h_row_past_the_limit_takes_the_kv_that_puts_its_damping_there(backend):
    # With the weights at zero u = −(K_v + r) s row by row, r = K_θ θ_max = 1 the robust term, so
    # u shows the K_v the step used. Per h row a = J_i M⁻¹ J_iᵀ, and the limit L = 0.02/dt = 20 1/s:
    # row 2 alone would damp at (9 + 1) × 3.14 = 31.4 1/s, past L: K_v = L/a − r = 5.37; row 3 at
    # (9 + 1) × 0.5 = 5 1/s, within L: K_v = 9. The h rows do not couple through M⁻¹ (diagonal, and
    # rows along different joints), so together they damp at their largest own rate. The tool
    # rows are far past L and never scheduled.
    mobility = np.diag([2.0, 1.5, 4.0])
    gains = NeuralGains(kv=(900.0, 800.0), lam=(10.0, 8.0), h_kv=9.0, h_lam=7.0,
                        h_mobility=mobility, h_rate_limit=0.02).with_gamma(0.0)  # fmt: skip
    jacobian = np.array(
        [
            [3.0, 1.0, 0.0],
            [0.0, 2.0, 1.0],
            [np.sqrt(3.14 / 2.0), 0.0, 0.0],
            [0.0, np.sqrt(1 / 3), 0.0],
        ]
    )
    a = np.array([row @ mobility @ row for row in jacobian])  # J_i M⁻¹ J_iᵀ
    robust = gains.k_theta * gains.theta_max  # ‖θ̂‖ = 0
    limit = 0.02 / PERIOD
    assert (9.0 + robust) * a[3] < limit < (9.0 + robust) * a[2]
    expected = np.array([900.0, 800.0, limit / a[2] - robust, 9.0])
    controller = NeuralAdaptiveController(gains, NetworkShape(init_range=0.0), backend)
    m = 4
    controller.reset(controller_task(3, m, 2), PERIOD)
    controller.compute(_signals(jacobian))
    _, s, u = np.split(controller.diagnostic_vector[: 3 * m], 3)
    np.testing.assert_allclose(u, -(expected + robust) * s, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(controller.kv, expected, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose((expected[2] + robust) * a[2], limit, rtol=1e-13)  # its damping
    assert controller.diagnostic_fields()["h_kv_share"] == 2
    np.testing.assert_allclose(
        controller.diagnostic_vector[3 * m + 1 :], [expected[2] / 9.0, 1.0], atol=1e-13
    )
    np.testing.assert_allclose(
        controller.feedback_damping(), expected + robust, rtol=1e-13
    )  # what the stability diagnostics read


def _parallel_h_rows(size: float, shift_y: float, shift_z: float):
    """Gains (L·dt = 0.02, frozen weights), a 5-row J with two tool rows and three h rows along one
    joint motion of length ``size`` (the second shifted by ``shift_y`` in y, the third scaled by 0.9
    and shifted by −``shift_z`` in z), its K_v, the robust damping r and L [1/s]."""
    gains = NeuralGains(kv=(900.0, 800.0), lam=(10.0, 8.0), h_kv=9.0, h_lam=7.0,
                        h_mobility=MOBILITY, h_rate_limit=0.02).with_gamma(0.0)  # fmt: skip
    motion = size * np.array([1.0, 0.3, 0.2])
    jacobian = np.vstack([[3.0, 1.0, 0.0], [0.0, 2.0, 1.0], motion, motion + np.array([0.0, shift_y, 0.0]),
                          0.9 * motion - np.array([0.0, 0.0, shift_z])])  # fmt: skip
    kv = np.array([900.0, 800.0, 9.0, 9.0, 9.0])
    return gains, jacobian, kv, gains.k_theta * gains.theta_max, 0.02 / PERIOD


@pytest.mark.parametrize("backend", ["compiled", "numpy"])
def test_h_rows_stiffened_along_one_motion_share_one_limit(backend):
    # A barrier's curvature stiffens every h row along the same joint motion: here three h rows
    # whose J_h rows are nearly parallel, each alone at 13–17 1/s, within L = 20 1/s, together far
    # past it. Their K_v is cut by one factor c, the largest that keeps the block's λ_max at L: found
    # here by bisection on numpy's eigvalsh, against the schedule's Newton steps on Jacobi's method.
    gains, jacobian, kv, robust, limit = _parallel_h_rows(0.78, 0.05, 0.04)
    alone = (9.0 + robust) * np.einsum("ij,jk,ik->i", jacobian[2:], MOBILITY, jacobian[2:])
    assert np.all(alone < limit) and _block_rate(kv, jacobian, 2, MOBILITY, robust) > 2 * limit
    low, high = 0.0, 1.0
    for _ in range(60):
        middle = 0.5 * (low + high)
        scaled = np.concatenate([kv[:2], middle * kv[2:]])
        low, high = (
            (middle, high)
            if _block_rate(scaled, jacobian, 2, MOBILITY, robust) <= limit
            else (low, middle)
        )
    controller = NeuralAdaptiveController(gains, NetworkShape(init_range=0.0), backend)
    controller.reset(controller_task(3, 5, 2), PERIOD)
    controller.compute(_signals(jacobian))
    np.testing.assert_allclose(controller.kv, np.concatenate([kv[:2], low * kv[2:]]), rtol=1e-12)
    np.testing.assert_allclose(
        _block_rate(controller.kv, jacobian, 2, MOBILITY, robust), limit, rtol=1e-12
    )
    np.testing.assert_allclose(controller.diagnostic_vector[3 * 5 + 1 :], [low] * 3, rtol=1e-12)
    assert 0.1 < low < 0.6


@pytest.mark.parametrize("backend", ["compiled", "numpy"])
def test_where_the_robust_term_alone_passes_the_limit_a_row_it_does_not_stiffen_keeps_its_kv(
    backend,
):
    # Row 3's robust term alone damps at r·a = 1 × 25 = 25 1/s, past L = 20 1/s: that row keeps no
    # K_v, and no K_v can bring the block within L. Row 2 (5 1/s) does not couple with row 3
    # (M⁻¹ diagonal, rows along different joints): its K_v adds nothing to the block's rate, and it
    # keeps its 9.
    gains = NeuralGains(h_kv=9.0, h_mobility=np.diag([2.0, 1.5, 4.0]), h_rate_limit=0.02)
    controller = NeuralAdaptiveController(
        gains.with_gamma(0.0), NetworkShape(init_range=0.0), backend
    )
    controller.reset(controller_task(3, 4, 2), PERIOD)
    jacobian = np.array(
        [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, np.sqrt(1 / 3), 0.0], [0.0, 0.0, 2.5]]
    )
    controller.compute(_signals(jacobian))
    np.testing.assert_allclose(controller.kv, [20.0, 20.0, 9.0, 0.0], rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("backend", ["compiled", "numpy"])
def test_where_the_robust_term_alone_passes_the_limit_coupled_rows_add_at_most_the_slack(backend):
    # Three nearly parallel h rows, each within L on its robust term alone, together past it on
    # that term (λ₀ > L): their K_v may raise the block's rate to (1 + FLOOR_SLACK) λ₀ and no
    # further (numpy's eigvalsh, against the schedule's Jacobi). With K_v = 9 on every row they
    # would reach several times λ₀.
    gains, jacobian, kv, robust, limit = _parallel_h_rows(2.0, 0.1, 0.1)
    alone = robust * np.einsum("ij,jk,ik->i", jacobian[2:], MOBILITY, jacobian[2:])
    floor = _block_rate(kv * [1, 1, 0, 0, 0], jacobian, 2, MOBILITY, robust)
    assert np.all(alone < limit) and floor > limit
    assert _block_rate(kv, jacobian, 2, MOBILITY, robust) > 3 * floor
    controller = NeuralAdaptiveController(gains, NetworkShape(init_range=0.0), backend)
    controller.reset(controller_task(3, 5, 2), PERIOD)
    controller.compute(_signals(jacobian))
    rate = _block_rate(controller.kv, jacobian, 2, MOBILITY, robust)
    np.testing.assert_allclose(rate, (1 + FLOOR_SLACK) * floor, rtol=1e-12)
    assert np.all(controller.kv[2:] > 0) and np.all(controller.kv[2:] < 9.0)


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
    assert rates.max() <= gains.h_rate_limit  # no h row starts scheduled, alone
    block = _block_rate(kv, jacobian, robot.m, inverse, robust) * prepared.scenario.period
    assert rates.max() <= block <= gains.h_rate_limit  # nor together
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


def test_rows_that_each_hold_their_rate_hold_it_together_where_the_barrier_stiffens_them(tmp_path):
    # Random arm 304 with a barrier twice the default's stiffness (κ = 100), its curvature flat
    # from s/2 on (inner = 1, the barrier before its rise): it stiffens the four h rows along one
    # joint motion. Each row held to L alone, the loop diverged (238.6 mm RMS,
    # docs/strategies.md); the rows' common factor holds the block, and the run completes.
    urdf = tmp_path / "random304.urdf"
    urdf.write_text(random_arm_urdf(304, 7), encoding="utf-8")
    ball = Obstacle("sphere", (0.365, 0.411, 0.321), radius=0.05, name="ball")
    base = nnac.scenario_for(str(urdf))
    strategy = {**base.strategy, "kind": "augmented", "criterion": "rest_posture"}
    start = replace(base, strategy=strategy).prepare()
    barrier = Clearance(start.robot, (ball,), start=start.q0, stiffness=100.0, inner=1.0)
    strategy = {**strategy, "criterion": ["rest_posture", barrier]}
    prepared = replace(base, strategy=strategy, obstacles=(ball,)).prepare()
    log = prepared.run()
    assert log.status == "complete" and log.rms_error(5.0) < 5e-3
    assert log.clearance.min() > 0.02
    assert log.diagnostics["h_kv_share"].min() < 0.5
