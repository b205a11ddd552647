"""The paper's controller on the default scenario, against an independent implementation's figures.

Reference figures (an independent implementation of the same equations, same scenario): RMS tool error
over the last 5 s of 20, 40, 60 s runs about 4.8, 2.6, 1.8 mm; ‖θ̂‖ 19.94 → 20.02 over the last 5 s
of a 60 s run.
"""

from __future__ import annotations

import re
from dataclasses import replace

import numpy as np
import pytest

from nnac import ConfigurationError, ShapeError, SimulationDivergedError, TrajectoryError
from nnac.control.controllers import NeuralAdaptiveController, NeuralGains
from nnac.setup.scenario import default_scenario
from nnac.sim.simulation import simulate
from nnac.tasks.cartesian import CartesianTask
from nnac.trajectories import Circle


def run(scenario):
    return scenario.run()


def independent_rate(robot, q0, shape, kv: float) -> float:
    """λ_max(M⁻¹ Jᵀ D J) [1/s] with D = K_v + K_θ(‖θ̂₀‖ + θ_max) (the paper's K_θ, θ_max), through
    the symmetric form L⁻¹ Jᵀ D J L⁻ᵀ (M = L Lᵀ), not the code's eigen-solve."""
    from nnac.control.networks import NetworkWeights

    lower = np.linalg.cholesky(robot.mass_matrix(q0))
    jacobian = robot.jacobian(q0)
    theta0 = NetworkWeights.initial(robot.n, robot.m, shape).norm()
    joint = (kv + 0.1 * (theta0 + 10.0)) * jacobian.T @ jacobian
    return float(np.linalg.eigvalsh(np.linalg.solve(lower, np.linalg.solve(lower, joint).T)).max())


@pytest.fixture(scope="module")
def default_log():
    return run(default_scenario())


@pytest.fixture(scope="module")
def long_log():
    return run(replace(default_scenario(), duration=60.0))


def rms_between(log, start, end):
    mask = (log.t >= start - 1e-12) & (log.t <= end + 1e-12)
    return float(np.sqrt(np.mean(np.sum(log.e[mask] ** 2, axis=1))))


def test_default_scenario_tracks_within_6_mm(default_log):
    assert default_log.status == "complete"
    assert default_log.t[-1] == pytest.approx(20.0)
    assert default_log.rms_error(5.0) <= 6e-3
    # it starts on the circle: no initial error
    assert np.linalg.norm(default_log.e[0]) < 1e-12


def test_adaptation_off_is_at_least_20_times_worse(default_log):
    frozen = run(replace(default_scenario(), adaptation=False))
    assert frozen.rms_error(5.0) >= 20 * default_log.rms_error(5.0)
    np.testing.assert_array_equal(frozen.theta_norm, frozen.theta_norm[0])  # Γ = 0: nothing moves


def test_weights_stay_bounded_and_the_error_keeps_falling(long_log):
    window = long_log.window(5.0)
    theta = long_log.theta_norm[window]
    assert theta[-1] / theta[0] - 1 < 0.01
    assert np.all(np.isfinite(long_log.theta_norm))
    errors = [rms_between(long_log, end - 5, end) for end in (20, 40, 60)]
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 0.5 * errors[0]


def test_the_20_s_run_is_the_prefix_of_the_60_s_run(default_log, long_log):
    rows = default_log.t.size
    np.testing.assert_array_equal(default_log.q, long_log.q[:rows])


def test_halving_the_control_period_changes_the_error_by_less_than_5_percent(default_log):
    finer = run(replace(default_scenario(), period=5e-4))
    change = abs(finer.rms_error(5.0) / default_log.rms_error(5.0) - 1)
    assert change < 0.05


def test_same_seed_gives_the_same_log_bit_for_bit():
    short = replace(default_scenario(), duration=2.0)
    a, b = run(short), run(short)
    for name in ("q", "qd", "x", "tau"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    np.testing.assert_array_equal(a.theta_norm, b.theta_norm)
    other = run(replace(short, shape=replace(short.shape, seed=1)))
    assert not np.array_equal(a.q, other.q)


def test_numpy_reference_backend_runs_the_same_loop():
    short = replace(default_scenario(), duration=0.5)
    compiled, reference = run(short), run(replace(short, backend="numpy"))
    np.testing.assert_allclose(compiled.q, reference.q, atol=1e-10)
    np.testing.assert_allclose(compiled.tau, reference.tau, atol=1e-9)


def test_euler_plant_converges_to_the_rk4_result():
    base = replace(default_scenario(), duration=5.0)
    rk4 = run(base)
    euler = run(replace(base, integrator="euler", substeps=4))
    assert abs(euler.rms_error(2.0) / rk4.rms_error(2.0) - 1) < 0.05


def test_divergence_stops_with_the_time_and_keeps_the_log():
    # adaptation gains far too high, actuators without effort limits: the weights run away
    scenario = replace(default_scenario(), duration=2.0, gains=NeuralGains().with_gamma(1e4))
    with pytest.raises(
        SimulationDivergedError,
        match=r"simulation diverged at t = \d+\.\d{4} s: .*‖θ̂‖ = .*λ·dt = .*lower K_v, Λ or Γ",
    ) as info:
        scenario.run(limit_effort=False)
    error = info.value
    # the start's λ·dt, against λ_max(M⁻¹JᵀDJ) computed here from the paper's gains
    robot = scenario.robot()
    q0 = robot.start_posture
    stated = float(re.search(r"λ·dt = ([\d.e+-]+)", str(error)).group(1))
    assert stated == pytest.approx(
        independent_rate(robot, q0, scenario.shape, 20.0) * scenario.period, rel=5e-3
    )
    assert 0 < error.time < 2.0
    assert error.log is not None and error.log.status == "diverged"
    assert error.log.t[-1] <= error.time + 1e-12
    assert np.all(np.isfinite(error.log.q))


def test_gains_the_loop_cannot_hold_are_refused_before_the_run():
    scenario = replace(default_scenario(), duration=2.0, gains=NeuralGains(kv=5e4))
    with pytest.raises(ConfigurationError) as refusal:
        scenario.run()
    message = str(refusal.value)
    assert message.startswith("gains: too stiff for the control period")
    # the figure, against an independent symmetric computation of λ_max(M⁻¹JᵀDJ)
    robot = scenario.robot()
    q0 = scenario.initial_configuration(robot)
    rate = independent_rate(robot, q0, scenario.shape, 5e4)
    stated = float(re.search(r"λ = ([\d.e+]+) 1/s", message).group(1))
    assert stated == pytest.approx(rate, rel=5e-3)
    assert "the tool rows are the stiffest: lower K_v (--kv)" in message
    period = float(re.search(r"a control period of at most ([\d.e-]+) s", message).group(1))
    assert period == pytest.approx(0.5 / rate, rel=5e-3) and period < scenario.period


def test_gains_near_the_limit_are_warned_about():
    from nnac.control.stability import loop_stiffness
    from nnac.exceptions import NnacWarning

    scenario = replace(default_scenario(), duration=0.05, gains=NeuralGains(kv=400.0))
    with pytest.warns(
        NnacWarning, match=r"gains close to what the control period can hold: .*λ·dt = 1\.\d+"
    ):
        log = scenario.run()
    # the figure is the eigenvalue of M⁻¹ J_eᵀ D J_e, computed here independently
    robot = scenario.robot()
    q0 = robot.start_posture
    jac = robot.jacobian(q0)
    damping = 400.0 + 0.1 * (log.theta_norm[0] + 10.0)
    expected = np.max(
        np.linalg.eigvals(np.linalg.solve(robot.mass_matrix(q0), damping * jac.T @ jac)).real
    )
    assert log.metadata["loop_rate_per_s"] == pytest.approx(expected, rel=1e-9)
    assert loop_stiffness(robot, jac, np.full(2, damping), q0, 1e-3).rate == pytest.approx(expected)


def test_ctrl_c_keeps_what_was_simulated():
    class Interrupting(NeuralAdaptiveController):
        calls = 0

        def compute(self, signals):
            self.calls += 1
            if self.calls > 300:
                raise KeyboardInterrupt
            return super().compute(signals)

    scenario = default_scenario()
    task = scenario.task()
    log = simulate(task, Interrupting(), [0.3, 0.9, 0.9], duration=1.0)
    assert log.status == "interrupted"
    assert log.t.size == 300 and log.q.shape == (300, 3)
    assert np.all(np.isfinite(log.q))


# ---------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"kv": 0.0}, r"kv: must be > 0 N·s/m on every row, got 0.0"),
        ({"lam": -1.0}, r"lam: must be > 0 1/s on every row, got -1.0"),
        ({"kv": (20.0, -1.0)}, r"kv: must be > 0 N·s/m on every row"),
        ({"kappa": -0.1}, r"kappa: must be >= 0 on every row, got -0.1"),
        ({"gamma_m_output": float("nan")}, r"gamma_m_output: must be >= 0, got nan"),
        (
            {"regressor_sign": "plus"},
            r"regressor_sign: unknown value 'plus'; valid: derived, paper",
        ),
    ],
)
def test_bad_gains(changes, message):
    with pytest.raises(ConfigurationError, match=message):
        NeuralGains(**changes)


def test_per_row_gains_must_match_the_task():
    scenario = replace(default_scenario(), duration=0.1, gains=NeuralGains(kv=(20.0, 20.0, 10.0)))
    with pytest.raises(ConfigurationError, match=r"kv: has 3 rows but there are 2 tool rows"):
        run(scenario)


def test_wrong_initial_shape(planar3r):
    task = CartesianTask(planar3r, Circle([0.5, 0.5], 0.1, 5.0))
    with pytest.raises(ShapeError, match=r"q0: expected shape \(3,\), got \(2,\)"):
        simulate(task, NeuralAdaptiveController(), [0.1, 0.2], duration=0.1)


def test_nan_in_the_state_is_refused(planar3r):
    task = CartesianTask(planar3r, Circle([0.5, 0.5], 0.1, 5.0))
    with pytest.raises(ConfigurationError, match=r"q0: has a non-finite entry"):
        simulate(task, NeuralAdaptiveController(), [0.1, np.nan, 0.2], duration=0.1)
    with pytest.raises(ConfigurationError, match=r"qd0: has a non-finite entry"):
        simulate(task, NeuralAdaptiveController(), [0.1, 0.1, 0.2], [0, np.inf, 0], duration=0.1)


def test_trajectory_out_of_reach(planar3r):
    task = CartesianTask(planar3r, Circle([1.3, 0.0], 0.2, 5.0))
    with pytest.raises(
        TrajectoryError,
        match=r"the desired position \[1\.5, 0\.0\] m at t = 0\.000 s is 1\.500 m from the first joint, beyond the reach of planar3r \(1\.200 m\)",
    ):
        simulate(task, NeuralAdaptiveController(), [0.3, 0.9, 0.9], duration=1.0)


def test_trajectory_dimension_must_match_the_task(planar3r):
    with pytest.raises(
        ConfigurationError, match=r"trajectory: has 3 coordinates but the task 'xz' takes 2"
    ):
        CartesianTask(planar3r, Circle([0.5, 0.0, 0.5], 0.1, 5.0))


@pytest.mark.parametrize("value", [0.0, -1.0, float("nan")])
def test_bad_duration_and_period(planar3r, value):
    task = CartesianTask(planar3r, Circle([0.5, 0.5], 0.1, 5.0))
    with pytest.raises(ConfigurationError, match=r"duration: must be > 0 s"):
        simulate(task, NeuralAdaptiveController(), [0.3, 0.9, 0.9], duration=value)
    with pytest.raises(ConfigurationError, match=r"period: must be > 0 s"):
        simulate(task, NeuralAdaptiveController(), [0.3, 0.9, 0.9], duration=1.0, period=value)


def test_a_criterion_undefined_mid_run_is_named(planar3r):
    from nnac.tasks.augmented import AugmentedTask
    from nnac.tasks.criteria import JointDisplacement

    q0 = np.array([0.3, 0.9, 0.9])

    class DefinedNearTheStart(JointDisplacement):
        """½qᵀq, but undefined once a joint has moved 0.05 rad from the start (like a barrier)."""

        def gradient(self, q):
            return q.copy() if np.abs(q - q0).max() < 0.05 else np.full(q.size, np.nan)

    circle = Circle.starting_at(planar3r.position(q0), 0.2, 5.0)
    task = AugmentedTask(CartesianTask(planar3r, circle), DefinedNearTheStart())
    with pytest.raises(
        SimulationDivergedError,
        match=r"the task's coordinates or Jacobian became non-finite at q = .*joint-limit barrier",
    ) as info:
        simulate(task, NeuralAdaptiveController(), q0, duration=5.0)
    assert "too stiff" not in str(info.value)


def test_progress_bar_reports_on_stderr(capsys):
    from nnac.sim.simulation import _Progress

    bar = _Progress(20.0, 20000, enabled=True)  # stderr here is no terminal: whole lines
    bar.update(5000)
    bar.close()
    err = capsys.readouterr().err
    assert "5.00/20.00 s sim" in err and err.endswith("\n")
    quiet = _Progress(20.0, 20000, enabled=False)
    quiet.update(5000)
    assert capsys.readouterr().err == ""
