"""The baselines on cases with known answers, the comparison table, and the learned-model diagnostic."""

from __future__ import annotations

import csv
from dataclasses import replace

import numpy as np
import pytest
from conftest import load_robot

from nnac.app.cli import main
from nnac.control.controllers import CartesianPD, OperationalSpaceController, PDGravity, SlotineLi
from nnac.control.controllers.slotine_li import mixed_regressor, true_parameters
from nnac.setup.scenario import default_scenario
from nnac.sim.plant import Plant
from nnac.sim.sensors import VelocityNoise
from nnac.sim.simulation import simulate
from nnac.tasks.cartesian import CartesianTask
from nnac.trajectories import MinimumJerkLine


def run(controller, duration=20.0, **options):
    scenario = default_scenario()
    robot = scenario.robot()
    task = scenario.task(robot)
    return simulate(task, controller, robot.start_posture, duration=duration, **options)


def test_osc_with_the_exact_model_tracks_the_circle_below_half_a_millimetre():
    robot = load_robot("planar3r")
    log = run(OperationalSpaceController(robot))
    after_transient = log.t >= 2.0
    assert np.linalg.norm(log.e[after_transient], axis=1).max() < 0.5e-3


def test_pd_with_exact_gravity_holds_a_still_target_exactly(planar3r):
    q0 = planar3r.start_posture
    start = planar3r.position(q0)
    task = CartesianTask(planar3r, MinimumJerkLine(start, start, 1.0))
    log = simulate(task, PDGravity(planar3r), q0, duration=3.0)
    assert np.abs(log.e).max() < 1e-9
    assert np.abs(log.q - q0).max() < 1e-9
    sagging = simulate(task, CartesianPD(), q0, duration=3.0)  # without the model it sags
    assert np.linalg.norm(sagging.e[-1]) > 1e-2


def test_mixed_regressor_is_exact(rng):
    robot = load_robot("panda")
    q, qd, qd_r, qdd_r = (rng.normal(size=7) for _ in range(4))
    regressor = mixed_regressor(robot.model, robot.model.createData(), q, qd, qd_r, qdd_r)
    expected = robot.mass_matrix(q) @ qdd_r + robot.coriolis_matrix(q, qd) @ qd_r + robot.gravity(q)
    np.testing.assert_allclose(regressor @ true_parameters(robot), expected, atol=1e-10)


def test_slotine_li_parameters_move_toward_the_truth_on_the_circle():
    """Along the run, the error of the parameters it can identify shrinks (measured: to 0.47 after
    20 s with Γ = 1; it then plateaus, see docs/baselines.md), and so does the torque the estimate mispredicts."""
    robot = load_robot("planar3r")
    truth = true_parameters(robot)
    log = run(
        SlotineLi(robot, gamma=1.0), snapshot_every=0.5
    )  # every link 50 % heavier at the start
    estimates = log.snapshots["state"]
    np.testing.assert_allclose(estimates[0], 1.5 * truth)
    # the regressors of the visited states, with the accelerations the arm had, span what is identifiable
    data = robot.model.createData()
    accelerations = np.gradient(log.qd, log.t, axis=0)
    rows = np.arange(1, log.t.size - 1, 100)
    stacked = np.vstack(
        [
            mixed_regressor(robot.model, data, log.q[k], log.qd[k], log.qd[k], accelerations[k])
            for k in rows
        ]
    )
    _, singular, vt = np.linalg.svd(stacked, full_matrices=False)
    identifiable = vt[singular > 1e-6 * singular[0]]
    assert identifiable.shape[0] == 9  # the planar 3R arm's base parameters
    start, end = estimates[0] - truth, estimates[-1] - truth
    assert np.linalg.norm(identifiable @ end) < 0.6 * np.linalg.norm(identifiable @ start)
    assert np.linalg.norm(stacked @ end) < 0.4 * np.linalg.norm(stacked @ start)


def test_payload_changes_the_plant_at_its_time(planar3r):
    plant = Plant(planar3r, 1e-3, payload_mass=1.0, payload_time=0.5)
    q, qd, tau = planar3r.start_posture, np.zeros(3), planar3r.gravity(planar3r.start_posture)
    before = plant.step(q, qd, tau, time=0.0)[1]
    after = plant.step(q, qd, tau, time=0.6)[1]
    np.testing.assert_allclose(before, 0.0, atol=1e-12)  # τ = g holds the arm without the payload
    # with it, the arm starts to fall as a 1 kg point at the tool says: (M + JᵀJ) q̈ = Jᵀ(0, −g)
    jacobian = planar3r.jacobian(q)
    heavier = planar3r.mass_matrix(q) + jacobian.T @ jacobian
    expected = np.linalg.solve(heavier, jacobian.T @ np.array([0.0, -9.81]))
    assert np.linalg.norm(after / 1e-3 - expected) < 0.02 * np.linalg.norm(expected)


def test_velocity_noise_reaches_the_controller_only(planar3r):
    seen = []

    class Recorder(CartesianPD):
        def compute(self, signals):
            seen.append(signals.qd.copy())
            return super().compute(signals)

    log = run(Recorder(), duration=0.2, sensor=VelocityNoise(0.01, seed=3))
    measured = np.array(seen)
    noise = measured[: log.qd.shape[0]] - log.qd
    assert 0.007 < noise.std() < 0.013
    quiet = run(CartesianPD(), duration=0.2)
    assert not np.array_equal(quiet.q, log.q)


def test_compare_writes_the_table_with_osc_best_and_pd_worst(tmp_path, capsys):
    out = tmp_path / "cmp"
    assert main(["compare", "--duration", "10", "--out", str(out)]) == 0
    with open(out / "table.csv") as handle:
        rows = list(csv.DictReader(handle))
    errors = {row["name"]: float(row["rms_error_last_5s_mm"]) for row in rows}
    assert len(errors) == 6
    assert min(errors, key=errors.get) == "OSC, exact model"
    assert max(errors, key=errors.get) == "Cartesian PD, no model"
    assert (out / "figure.png").is_file() and "| OSC, exact model |" in (
        out / "table.md"
    ).read_text()
    assert "results in" in capsys.readouterr().out


def test_learned_model_errors_start_at_one_and_the_bias_is_learned():
    from nnac.output.diagnostics import learned_model_errors

    scenario = replace(default_scenario(), duration=10.0)
    robot = scenario.robot()
    controller = scenario.controller()
    log = simulate(
        scenario.task(robot), controller, robot.start_posture, duration=10.0, snapshot_every=0.5
    )
    errors = learned_model_errors(log, scenario.task(robot), controller.shape)
    # second layers start at zero: M̂* = 0 and Ĥ* = 0, so both relative errors are exactly 1
    assert errors.inertia[0] == pytest.approx(1.0, abs=1e-12)
    assert errors.bias[0] == pytest.approx(1.0, abs=1e-12)
    assert errors.bias[-4:].max() < 0.3  # gravity is learned
    with pytest.raises(Exception, match=r"has no weight snapshots"):
        learned_model_errors(replace(log, snapshots={}), scenario.task(robot), controller.shape)
