"""The h rows' torque share (nnac.control.torque_share): where τ would pass the effort limits, the tool
rows' torque is sent and only the share α of the h rows' that fits; the controller, the loop, the
gains and a run that clipped without it."""

from __future__ import annotations

import re
from dataclasses import replace

import numpy as np
import pytest
from conftest import controller_task

import nnac
from nnac.app.run_summary import summary_table
from nnac.control.controllers import (
    EffortAware,
    NeuralAdaptiveController,
    NeuralGains,
    TaskSignals,
)
from nnac.control.loop import ClosedLoop
from nnac.control.torque_share import RELEASE_RATE, share_h_torque
from nnac.exceptions import ConfigurationError
from nnac.model.obstacles import Obstacle
from nnac.setup.overrides import apply_overrides

GRID = np.linspace(0.0, 1.0, 20001)


def _fits(tool, rest, alpha, lower, upper, slack=1e-12):
    torque = tool + alpha * rest
    return bool(np.all(torque <= upper + slack) and np.all(torque >= lower - slack))


def _fitting(tool, rest, lower, upper, slack=1e-12):
    """The shares of GRID under which τ_x + a τ_h stays within the limits, by brute force."""
    torque = tool[None, :] + GRID[:, None] * rest[None, :]
    within = np.all((torque <= upper + slack) & (torque >= lower - slack), axis=1)
    return GRID[within]


def _case(seed: int):
    rng = np.random.default_rng(seed)
    n, m, tool_rows = rng.integers(3, 8), None, rng.integers(1, 4)
    m = tool_rows + rng.integers(1, 4)
    jacobian = rng.normal(size=(m, n))
    u = rng.normal(scale=rng.choice([0.5, 3.0, 20.0]), size=m)
    upper = rng.uniform(1.0, 10.0, size=n)
    lower = -upper * rng.uniform(0.5, 1.0, size=n)
    return jacobian, u, tool_rows, lower, upper


@pytest.mark.parametrize("seed", range(300))
def test_alpha_is_the_largest_share_within_the_limits_and_the_tool_torque_is_kept(seed):
    jacobian, u, tool_rows, lower, upper = _case(seed)
    tool = jacobian[:tool_rows].T @ u[:tool_rows]
    rest = jacobian[tool_rows:].T @ u[tool_rows:]
    tau, shared_u = tool + rest, u.copy()
    alpha = share_h_torque(tau, jacobian, shared_u, tool_rows, lower, upper, 1.0)
    feasible = _fitting(tool, rest, lower, upper)
    if _fits(tool, rest, 1.0, lower, upper, slack=0.0):
        assert alpha == 1.0 and np.array_equal(shared_u, u)
        np.testing.assert_array_equal(tau, tool + rest)
        return
    if feasible.size:  # the largest α on a fine grid that fits, and nothing fits just above α
        assert max(feasible) <= alpha + 1e-12 <= max(feasible) + GRID[1] + 1e-12
        assert alpha == 1.0 or not _fits(tool, rest, alpha + 1e-6, lower, upper, slack=0.0)
        assert np.all(tau <= upper) and np.all(tau >= lower)  # exactly: no clip for the drive
    else:  # the largest α that keeps within the limits the joints whose tool torque is
        inside = (tool >= lower) & (tool <= upper)
        room = _fitting(tool[inside], rest[inside], lower[inside], upper[inside])
        assert max(room) <= alpha + 1e-12 <= max(room) + GRID[1] + 1e-12
    np.testing.assert_allclose(tau, tool + alpha * rest, atol=1e-9)
    np.testing.assert_array_equal(shared_u[:tool_rows], u[:tool_rows])
    np.testing.assert_allclose(shared_u[tool_rows:], alpha * u[tool_rows:], rtol=1e-15)
    np.testing.assert_allclose(jacobian.T @ shared_u, tau, atol=1e-9)  # the logged u gives τ


def _two_joints(jacobian: np.ndarray, cap: float) -> tuple[float, np.ndarray]:
    """α and τ for a worked case: two joints, one tool row and one h row, u = (1, 1), limits
    ±4 and ±4.5 [N·m]."""
    tau = jacobian.T @ np.ones(2)
    alpha = share_h_torque(tau, jacobian, np.ones(2), 1, np.array([-4.0, -4.5]),
                           np.array([4.0, 4.5]), cap)  # fmt: skip
    return alpha, tau


def test_where_no_share_fits_the_joints_with_room_bound_it_not_the_one_past_its_limit():
    # Joint 0: τ_x = 5 past the limit 4 and τ_h = 2 pushing it further: no α brings it back, and
    # the drive clips it whatever α is. Joint 1: τ_x = 0, τ_h = 6 against 4.5: α = 0.75, not 0
    # (which would cut the h rows' torque on every joint for the one it cannot help).
    jacobian = np.array([[5.0, 0.0], [2.0, 6.0]])
    alpha, tau = _two_joints(jacobian, 1.0)
    assert alpha == pytest.approx(0.75)
    np.testing.assert_allclose(tau, [6.5, 4.5])


def test_a_tool_torque_past_a_limit_that_the_h_rows_bring_back_takes_the_share_that_does():
    # Joint 0: τ_x = 5 past the limit 4, τ_h = −2 on it: α ≥ 0.5 fits it; joint 1: τ_x = 0,
    # τ_h = 6 against a limit of 4.5: α ≤ 0.75. α = 0.75, not 0 (which would leave joint 0 past).
    jacobian = np.array([[5.0, 0.0], [-2.0, 6.0]])
    alpha, tau = _two_joints(jacobian, 1.0)
    assert alpha == pytest.approx(0.75)
    np.testing.assert_allclose(tau, [3.5, 4.5])


@pytest.mark.parametrize("seed", range(100))
def test_a_cap_below_the_share_that_fits_binds_unless_the_limits_need_more(seed):
    # The same random cases under a random cap (mostly small, so that it often falls below the
    # least share that fits): where some share fits, α is the cap clipped into the fitting shares
    # (the limits first); where none does, the cap raised to the least share that brings back the
    # joints past their limits that τ_h can bring back, then lowered to the share that keeps the
    # joints with room within their limits.
    jacobian, u, tool_rows, lower, upper = _case(seed)
    cap = np.random.default_rng(1000 + seed).uniform(0.0, 1.0) ** 3
    tool = jacobian[:tool_rows].T @ u[:tool_rows]
    rest = jacobian[tool_rows:].T @ u[tool_rows:]
    tau, shared_u = tool + rest, u.copy()
    alpha = share_h_torque(tau, jacobian, shared_u, tool_rows, lower, upper, cap)
    feasible = _fitting(tool, rest, lower, upper)
    if feasible.size:
        expected = min(max(cap, feasible.min()), feasible.max())
        assert np.all(tau <= upper) and np.all(tau >= lower)
    else:
        inside = (tool >= lower) & (tool <= upper)
        room = _fitting(tool[inside], rest[inside], lower[inside], upper[inside]).max()
        back = [
            _fitting(tool[[j]], rest[[j]], lower[[j]], upper[[j]]) for j in np.flatnonzero(~inside)
        ]
        back = max([0.0] + [shares.min() for shares in back if shares.size])
        expected = min(room, max(cap, back))
    assert abs(alpha - expected) <= GRID[1] + 1e-12
    np.testing.assert_allclose(tau, tool + alpha * rest, atol=1e-9)
    np.testing.assert_allclose(shared_u[tool_rows:], alpha * u[tool_rows:], rtol=1e-15)


def test_where_no_share_fits_a_cap_still_yields_to_the_joint_the_h_rows_bring_back():
    # Joint 0: τ_x = 5 past 4, τ_h = −2 brings it back from α = 0.5 on; joint 1: τ_x = 5 past
    # 4.5 and τ_h = 0, which no α helps: no share fits. A cap of 0.1 leaves α at 0.5, joint 0 at
    # its limit (with the cap α = 0.1 would leave it at 4.8, for the drive to clip).
    jacobian = np.array([[5.0, 5.0], [-2.0, 0.0]])
    alpha, tau = _two_joints(jacobian, 0.1)
    assert alpha == pytest.approx(0.5)
    np.testing.assert_allclose(tau, [4.0, 5.0])


def test_within_the_limits_a_cap_below_one_still_binds_and_a_cap_of_one_changes_nothing():
    jacobian = np.array([[1.0, 0.0], [0.5, 2.0]])
    u = np.array([1.0, 1.0])
    limits = np.array([-10.0, -10.0]), np.array([10.0, 10.0])
    tau, shared_u = jacobian.T @ u, u.copy()
    assert share_h_torque(tau, jacobian, shared_u, 1, *limits, 1.0) == 1.0
    np.testing.assert_array_equal(tau, [1.5, 2.0])
    assert share_h_torque(tau, jacobian, shared_u, 1, *limits, 0.25) == 0.25
    np.testing.assert_allclose(tau, [1.0 + 0.25 * 0.5, 0.25 * 2.0])
    np.testing.assert_allclose(shared_u, [1.0, 0.25])


def test_a_cap_below_the_share_that_brings_a_joint_back_within_its_limit_yields_to_it():
    # Joint 0: τ_x = 5 past the limit 4, τ_h = −2 on it: only α ≥ 0.5 keeps it within; a cap of
    # 0.1 would leave it past (and the drive would clip it), so α = 0.5. Joint 1 (τ_h = 6 against
    # 4.5) puts all of τ past a limit too: the shares that fit are [0.5, 0.75].
    jacobian = np.array([[5.0, 0.0], [-2.0, 6.0]])
    alpha, tau = _two_joints(jacobian, 0.1)
    assert alpha == pytest.approx(0.5)
    np.testing.assert_allclose(tau, [4.0, 3.0])


def _controller(share: bool, backend: str) -> NeuralAdaptiveController:
    gains = NeuralGains(h_torque_share=share).with_gamma(0.0)
    controller = NeuralAdaptiveController(gains, backend=backend)
    controller.reset(controller_task(3, 4, 2), 1e-3)
    return controller


def _signals() -> TaskSignals:
    jacobian = np.array([[0.5, 0.2, 0.0], [0.0, 0.4, 0.3], [2.0, -1.0, 0.5], [0.3, 1.5, -2.0]])
    return TaskSignals(
        np.zeros(3), np.array([0.1, -0.2, 0.3]), np.array([0.3, -0.2, 0.8, -0.6]), jacobian,
        np.zeros(4), np.zeros(4), np.zeros(4),
    )  # fmt: skip


@pytest.mark.parametrize("backend", ["compiled", "numpy"])
def test_the_controller_sends_the_tool_torque_and_the_h_share_that_fits(backend):
    plain = _controller(False, backend)
    full = plain.compute(_signals())
    u = plain.diagnostic_vector[8:12]
    tool = _signals().jacobian[:2].T @ u[:2]
    upper = np.abs(full).max() * np.array([0.5, 0.6, 0.7]) + np.abs(tool)
    shared = _controller(True, backend)
    shared.set_effort_limits(-upper, upper)
    tau = shared.compute(_signals())
    alpha = shared.diagnostic_vector[-1]
    assert "h_torque_share" in shared.diagnostic_fields() and 0.0 < alpha < 1.0
    np.testing.assert_allclose(tau, tool + alpha * (full - tool), atol=1e-12)
    assert np.all(np.abs(tau) <= upper)
    np.testing.assert_allclose(shared.diagnostic_vector[8:12], [*u[:2], *(alpha * u[2:])])


@pytest.mark.parametrize("backend", ["compiled", "numpy"])
def test_without_limits_or_h_rows_the_torque_is_the_papers(backend):
    plain = _controller(False, backend).compute(_signals())
    unlimited = _controller(True, backend)
    np.testing.assert_array_equal(unlimited.compute(_signals()), plain)  # no limits set
    assert unlimited.diagnostic_vector[-1] == 1.0
    unlimited.set_effort_limits(None, None)
    np.testing.assert_array_equal(unlimited.compute(_signals()), plain)
    tool_only = NeuralAdaptiveController(NeuralGains(h_torque_share=True).with_gamma(0.0))
    tool_only.reset(controller_task(3, 2, 2), 1e-3)
    assert "h_torque_share" not in tool_only.diagnostic_fields()
    tool_only.set_effort_limits(-np.full(3, 1e-3), np.full(3, 1e-3))
    signals = _signals()
    tool_signals = signals._replace(x=signals.x[:2], jacobian=signals.jacobian[:2],
                                    xd=np.zeros(2), xd_dot=np.zeros(2), xd_ddot=np.zeros(2))  # fmt: skip
    reference = NeuralAdaptiveController(NeuralGains().with_gamma(0.0))
    reference.reset(controller_task(3, 2, 2), 1e-3)
    np.testing.assert_array_equal(tool_only.compute(tool_signals), reference.compute(tool_signals))


@pytest.mark.parametrize("backend", ["compiled", "numpy"])
def test_limits_that_are_not_reached_leave_the_torque_and_u_bit_for_bit(backend):
    plain = _controller(False, backend)
    full = plain.compute(_signals())
    shared = _controller(True, backend)
    shared.set_effort_limits(-np.abs(full) - 1e-9, np.abs(full) + 1e-9)
    np.testing.assert_array_equal(shared.compute(_signals()), full)
    np.testing.assert_array_equal(shared.diagnostic_vector[:-1], plain.diagnostic_vector)
    assert shared.diagnostic_vector[-1] == 1.0


def test_both_backends_share_the_same_torque_under_the_kv_schedule():
    # Derived strategy-2 gains carry both the h rows' K_v schedule and the share; α < 1 here.
    gains = NeuralGains(
        h_torque_share=True, h_mobility=np.diag([2.0, 1.5, 4.0]), h_rate_limit=0.02
    ).with_gamma(0.0)
    unlimited = NeuralAdaptiveController(gains)
    unlimited.reset(controller_task(3, 4, 2), 1e-3)
    full = unlimited.compute(_signals())
    tool = _signals().jacobian[:2].T @ unlimited.diagnostic_vector[8:10]
    limit = np.full(3, 1.05 * np.abs(tool).max())  # the tool's torque fits, all of τ does not
    assert np.abs(full).max() > limit[0]
    taus, diagnostics = [], []
    for backend in ("compiled", "numpy"):
        controller = NeuralAdaptiveController(gains, backend=backend)
        controller.reset(controller_task(3, 4, 2), 1e-3)
        controller.set_effort_limits(-limit, limit)
        taus.append(controller.compute(_signals()))
        diagnostics.append(controller.diagnostic_vector.copy())
    assert set(controller.diagnostic_fields()) >= {"h_kv_share", "h_torque_share"}
    assert 0.0 <= diagnostics[0][-1] < 1.0
    np.testing.assert_allclose(taus[0], taus[1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(diagnostics[0], diagnostics[1], rtol=0, atol=1e-12)


def test_a_reset_forgets_the_limits_until_the_loop_sets_them_again():
    plain = _controller(False, "compiled")
    full = plain.compute(_signals())
    tool = _signals().jacobian[:2].T @ plain.diagnostic_vector[8:10]
    limit = np.full(3, 1.05 * np.abs(tool).max())  # the tool's torque fits, all of τ does not
    controller = _controller(True, "compiled")
    controller.set_effort_limits(-limit, limit)
    assert not np.array_equal(controller.compute(_signals()), full)  # the limits act
    controller.reset(controller_task(3, 4, 2), 1e-3)
    np.testing.assert_array_equal(controller.compute(_signals()), full)
    assert controller.diagnostic_vector[-1] == 1.0


@pytest.mark.parametrize("backend", ["compiled", "numpy"])
def test_after_a_yield_alpha_rises_at_the_release_rate_and_a_reset_starts_it_at_one(backend):
    plain = _controller(False, backend)
    full = plain.compute(_signals())
    tool = _signals().jacobian[:2].T @ plain.diagnostic_vector[8:10]
    tight = np.full(3, 1.05 * np.abs(tool).max())  # the tool's torque fits, all of τ does not
    controller = _controller(True, backend)
    controller.set_effort_limits(-tight, tight)
    controller.compute(_signals())
    alpha = yielded = controller.diagnostic_vector[-1]
    assert alpha < 0.5
    controller.set_effort_limits(-10 * np.abs(full) - 1, 10 * np.abs(full) + 1)  # all of τ fits
    step = RELEASE_RATE * 1e-3
    shares = []
    while alpha < 1.0 and len(shares) < 100:
        tau = controller.compute(_signals())
        shares.append(controller.diagnostic_vector[-1])
        np.testing.assert_allclose(tau, tool + shares[-1] * (full - tool), atol=1e-12)
        alpha = shares[-1]
    expected = np.minimum(1.0, yielded + step * np.arange(1, len(shares) + 1))
    np.testing.assert_allclose(shares, expected, rtol=1e-12)
    assert shares[-1] == 1.0 and len(shares) <= int(np.ceil(1.0 / step))
    np.testing.assert_array_equal(controller.compute(_signals()), full)  # and the paper's τ again
    controller.set_effort_limits(-tight, tight)
    controller.compute(_signals())
    controller.set_effort_limits(None, None)  # no limits: nothing to yield to, α = 1 at once
    np.testing.assert_array_equal(controller.compute(_signals()), full)
    controller.set_effort_limits(-10 * np.abs(full) - 1, 10 * np.abs(full) + 1)
    np.testing.assert_array_equal(controller.compute(_signals()), full)
    controller.set_effort_limits(-tight, tight)
    controller.compute(_signals())
    controller.reset(controller_task(3, 4, 2), 1e-3)
    controller.set_effort_limits(-10 * np.abs(full) - 1, 10 * np.abs(full) + 1)
    np.testing.assert_array_equal(controller.compute(_signals()), full)  # no cap left over


class _Recorder(NeuralAdaptiveController):
    def set_effort_limits(self, lower, upper):
        self.limits = (lower, upper)
        super().set_effort_limits(lower, upper)


@pytest.mark.parametrize("limit_effort", [True, False])
def test_the_loop_gives_the_controller_the_limits_it_clips_to_and_none_where_it_does_not(
    limit_effort,
):
    prepared = nnac.scenario_for("planar3r").prepare()
    controller = _Recorder(prepared.controller.gains, prepared.controller.shape)
    assert isinstance(controller, EffortAware)
    loop = ClosedLoop(
        prepared.task, controller, prepared.scenario.period, limit_effort=limit_effort
    )
    loop.reset(prepared.q0)
    lower, upper = controller.limits
    if limit_effort:
        np.testing.assert_array_equal(upper, prepared.robot.effort_limits)
        np.testing.assert_array_equal(lower, -prepared.robot.effort_limits)
    else:
        assert lower is None and upper is None


def test_the_share_is_a_bool_kept_out_of_the_papers_gains_dict():
    assert "h_torque_share" not in NeuralGains().to_dict()
    assert NeuralGains(h_torque_share=True).to_dict()["h_torque_share"] is True
    with pytest.raises(ConfigurationError, match="h_torque_share: must be true or false"):
        NeuralGains(h_torque_share="yes")


def test_derived_strategy_2_gains_share_the_h_torque_and_a_scenario_can_turn_it_off():
    panda = nnac.scenario_for("panda")
    assert panda.prepare().controller.gains.h_torque_share
    cartesian = replace(panda, strategy={"kind": "cartesian"})
    assert not cartesian.prepare().controller.gains.h_torque_share
    off = apply_overrides(panda, {"controller": {"h_torque_share": False}})
    assert not off.prepare().controller.gains.h_torque_share


def test_a_panda_run_that_clipped_its_way_off_the_path_holds_it_and_the_sphere():
    # Near the top of the Panda's circle the wrist starts inside the barrier's reach of a 3 cm
    # sphere: its h rows ask for more torque than the wrist joints have. Clipped joint by joint,
    # 6 % of the steps clip and the run ends degraded; with the share it completes, 2 cm clear.
    base = nnac.scenario_for("panda")
    scenario = replace(
        base,
        obstacles=(Obstacle("sphere", (0.110, 0.012, 0.821), radius=0.03, name="ball"),),
        strategy={**base.strategy, "criterion": "rest_posture+clearance"},
    )
    log = scenario.run()
    assert log.status == "complete" and log.rms_error(5.0) < 5e-3
    assert log.clearance.min() > 0.02
    share = log.diagnostics["h_torque_share"]
    assert share.min() < 0.5  # it was the share that held it
    yielded = int(np.count_nonzero(share < 1.0))
    assert log.summary()["h_torque_shared_steps"] == yielded > 0
    assert re.search(rf"h torque yielded +{yielded} of {log.t.size - 1} steps", summary_table(log))
    clipped = apply_overrides(scenario, {"controller": {"h_torque_share": False}}).run()
    assert clipped.saturated.mean() > 0.05 and clipped.status != "complete"


@pytest.mark.parametrize(
    "lower, upper",
    [
        (np.full(3, -1.0), None),
        (np.full(2, -1.0), np.full(2, 1.0)),
        (np.full(3, 1.0), np.full(3, -1.0)),
        (np.full(3, np.nan), np.full(3, 1.0)),
        ("low", "high"),
        (["-1", "-1", "-1"], ["1", "1", "1"]),  # text that reads as numbers
        (np.full(3, -1.0), np.array([True, True, True])),
    ],
)
def test_bad_effort_limits_are_refused_in_one_line(lower, upper):
    controller = _controller(True, "compiled")
    with pytest.raises(ConfigurationError, match="effort limits: must be two arrays of 3 numbers"):
        controller.set_effort_limits(lower, upper)
