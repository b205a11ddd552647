"""Saving and loading logs, scenario files, and the command line end to end."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
from conftest import ElbowAt

from nnac import ConfigurationError, NnacError
from nnac.app.cli import main
from nnac.setup.scenario import default_scenario
from nnac.setup.scenario_file import load_scenario
from nnac.sim.simulation import SimulationLog


@pytest.fixture(scope="module")
def short_log():
    return replace(default_scenario(), duration=0.3).run()


def test_log_round_trip(tmp_path, short_log):
    npz, summary = short_log.save(tmp_path / "run")
    loaded = SimulationLog.load(npz)
    for name in ("t", "q", "qd", "x", "xd", "tau", "saturated", "omega"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(short_log, name))
    np.testing.assert_array_equal(loaded.theta_norm, short_log.theta_norm)
    np.testing.assert_array_equal(loaded.s, short_log.s)
    document = json.loads(summary.read_text())
    assert document["summary"]["steps"] == 300
    assert document["metadata"]["robot"] == "planar3r"
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "run.json",
        "run.npz",
    ]  # no temp files left


def test_the_summarys_rms_error_is_over_the_last_five_seconds(tmp_path):
    """Recomputed from the logged x, x_d and t: the rows of the last 5 s counted by step (not by
    the log's time mask), on a 6 s run whose transient makes 4 s and 5 s disagree."""
    log = replace(default_scenario(), duration=6.0).run()
    period = log.t[1] - log.t[0]
    np.testing.assert_allclose(np.diff(log.t), period, rtol=1e-9)  # a uniform grid

    def rms_over(seconds):
        rows = round(seconds / period) + 1  # both ends of the window are logged samples
        error = (log.x - log.xd)[-rows:, : log.position_rows]
        return float(np.sqrt(np.mean(np.sum(error**2, axis=1))))

    five, four = rms_over(5.0), rms_over(4.0)
    assert abs(five - four) > 0.05 * five  # the test can tell the windows apart
    assert log.summary()["rms_error_last_5s_m"] == pytest.approx(five, rel=1e-12)
    _, saved = log.save(tmp_path / "run")
    summary = json.loads(saved.read_text())["summary"]
    assert summary["rms_error_last_5s_m"] == pytest.approx(five, rel=1e-12)


def test_a_failed_save_leaves_no_torn_file(tmp_path, short_log):
    replace(short_log, metadata={"tag": "old"}).save(tmp_path / "run")
    broken = replace(short_log, metadata={"bad": object()})  # its JSON cannot be written
    with pytest.raises(TypeError):
        broken.save(tmp_path / "run")
    # the summary that could not be written left the previous one whole, and no temporary file
    assert json.loads((tmp_path / "run.json").read_text())["metadata"] == {"tag": "old"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.json", "run.npz"]
    SimulationLog.load(tmp_path / "run")  # the arrays file is complete


def test_loading_a_missing_log(tmp_path):
    with pytest.raises(NnacError, match=r"no such log file"):
        SimulationLog.load(tmp_path / "nothing.npz")


def test_omega_is_half_q_squared(short_log):
    np.testing.assert_allclose(short_log.omega, 0.5 * np.sum(short_log.q**2, axis=1))
    assert short_log.omega[0] == pytest.approx(0.5 * (0.3**2 + 0.9**2 + 0.9**2))


@pytest.mark.parametrize("kind", ["cartesian", "augmented"])
def test_omega_is_the_runs_own_criterion_under_either_strategy(kind, tmp_path):
    rest, weights = np.array([0.0, 1.0, 0.5]), np.array([1.0, 0.5, 0.2])
    scenario = replace(default_scenario(), duration=0.3).with_strategy(
        kind, criterion="rest_posture", rest=rest.tolist(), weights=weights.tolist()
    )
    log = scenario.run()
    expected = 0.5 * np.sum(weights * (log.q - rest) ** 2, axis=1)
    np.testing.assert_allclose(log.omega, expected, rtol=1e-12)
    summary = log.summary()
    assert summary["omega_mean"] == pytest.approx(expected.mean(), rel=1e-12)
    assert summary["omega_final"] == pytest.approx(expected[-1], rel=1e-12)
    half = 0.5 * np.sum(log.q**2, axis=1)
    assert summary["half_q_squared_mean"] == pytest.approx(half.mean(), rel=1e-12)
    assert abs(summary["omega_mean"] - summary["half_q_squared_mean"]) > 0.1
    loaded = SimulationLog.load(log.save(tmp_path / "run")[0])
    np.testing.assert_array_equal(loaded.omega, log.omega)
    assert loaded.criterion_description["kind"] == "rest_posture"


def test_the_omega_figure_draws_a_users_criterion_on_both_runs(tmp_path, monkeypatch):
    from nnac.control.controllers import NeuralAdaptiveController
    from nnac.output import plots
    from nnac.sim.simulation import simulate
    from nnac.tasks.augmented import AugmentedTask
    from nnac.tasks.cartesian import CartesianTask
    from nnac.trajectories import Circle

    robot = default_scenario().robot()
    q0 = robot.start_posture
    circle = Circle.starting_at(robot.position(q0), 0.2, 5.0)
    criterion = ElbowAt()
    two = simulate(AugmentedTask(CartesianTask(robot, circle), criterion),
                   NeuralAdaptiveController(), q0, duration=0.5)  # fmt: skip
    one = simulate(CartesianTask(robot, circle), NeuralAdaptiveController(), q0, duration=0.5)
    with pytest.raises(ConfigurationError, match="cannot evaluate Ω along the strategy-1 run"):
        plots.plot_omega_comparison(two, one, tmp_path / "omega.png")
    one.attach_criterion(criterion)
    drawn = []
    figure_of = plots._figure
    monkeypatch.setattr(plots, "_figure", lambda *a: drawn.append(figure_of(*a)) or drawn[-1])
    plots.plot_omega_comparison(two, one, tmp_path / "omega.png")
    with_, without = drawn[0][1].get_lines()
    np.testing.assert_allclose(with_.get_ydata(), 0.5 * (two.q[:, 1] - 1.2) ** 2, rtol=1e-12)
    np.testing.assert_allclose(without.get_ydata(), 0.5 * (one.q[:, 1] - 1.2) ** 2, rtol=1e-12)
    assert (tmp_path / "omega.png").stat().st_size > 0


def test_importing_the_figures_leaves_the_users_matplotlib_backend_alone():
    code = (
        "import matplotlib; matplotlib.use('svg'); import nnac.output.plots, nnac.app.compare, nnac.app.commands; "
        "print(matplotlib.get_backend())"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "svg"


def test_scenario_file_overrides_the_defaults(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(
        """
[robot]
q0 = [0.2, 1.0, 0.8]
[trajectory]
radius = 0.1
[simulation]
duration = 3.0
integrator = "euler"
[controller]
kv = [20.0, 15.0]
gamma = 2.0
hidden = 4
seed = 3
adaptation = true
"""
    )
    scenario = load_scenario(path)
    assert scenario.duration == 3.0 and scenario.integrator == "euler"
    assert scenario.gains.kv == (20.0, 15.0) and scenario.gains.gamma_c_hidden == 2.0
    assert scenario.shape.hidden_m == 4 and scenario.shape.seed == 3
    assert scenario.trajectory == {"kind": "circle", "radius": 0.1, "period": 5.0}
    np.testing.assert_allclose(scenario.q0, [0.2, 1.0, 0.8])


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "[controler]\nkv = 1",
            r"scenario: unknown key 'controler'; valid keys: controller, disturbance, obstacles, plant, robot, simulation, strategy, trajectory",
        ),
        ("[controller]\nkw = 1", r"\[controller\]: unknown key 'kw'"),
        ("[simulation]\nduration = ", r"invalid TOML"),
        (
            '[trajectory]\nkind = "spiral"',
            r"trajectory.kind: unknown 'spiral'; valid: circle, line",
        ),
        (
            '[trajectory]\nkind = "line"\ngoal = [0.4, 0.7]\noffset = [0.1, 0.0]',
            r"trajectory: give a line's goal or its offset, not both",
        ),
    ],
)
def test_bad_scenario_files(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigurationError, match=message):
        scenario = load_scenario(path)
        scenario.task()


def test_cli_run_writes_log_summary_and_figures(tmp_path, capsys):
    out = tmp_path / "results"
    code = main(["run", "--duration", "0.5", "--out", str(out), "--quiet"])
    assert code == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == [
        "configurations.png",
        "log.json",
        "log.npz",
        "tool_path.png",
        "tracking_error.png",
    ]
    assert f"results in {out}/" in capsys.readouterr().out
    log = SimulationLog.load(out / "log")
    assert log.t[-1] == pytest.approx(0.5)


def test_cli_runs_a_line_without_adaptation(tmp_path):
    out = tmp_path / "line"
    code = main(["run", "--trajectory", "line", "--goal", "0.4,0.7", "--line-duration", "0.5",
                 "--duration", "1.0", "--no-adaptation", "--no-figures", "--out", str(out), "--quiet"])  # fmt: skip
    log = SimulationLog.load(out / "log")
    np.testing.assert_allclose(log.xd[-1], [0.4, 0.7])
    assert log.metadata["scenario"]["adaptation"] is False
    # without adaptation nothing holds the arm up against gravity: the run ends, but degraded
    sag = log.rms_error(0.5)
    assert sag > 0.12  # 10 % of planar3r's 1.2 m reach
    assert code == 3 and log.status == "degraded"
    assert log.metadata["verdict"][0].startswith(f"tracking lost: RMS error {sag * 1e3:.1f} mm")


def test_cli_reports_errors_in_one_line(tmp_path, capsys):
    code = main(["run", "--robot", "nosuch", "--out", str(tmp_path / "x")])
    assert code == 2
    assert "nnac: error: unknown robot 'nosuch'" in capsys.readouterr().err


def test_cli_info_describes_a_robot(capsys):
    assert main(["info", "panda"]) == 0
    out = capsys.readouterr().out
    assert "panda_joint7" in out and "redundancy n − m = 4" in out


@pytest.mark.parametrize(
    ("script", "expected"),
    [("paper_circle.py", "RMS error over the last 5 s"), ("custom_criterion.py", "joint 2:")],
)
def test_the_example_scripts_run(tmp_path, script, expected):
    import subprocess
    import sys
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent / "examples" / script
    result = subprocess.run(
        [sys.executable, str(path), "--duration", "0.5", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr
    assert expected in result.stdout
    assert any(tmp_path.glob("*.png"))


def test_the_hardware_loop_example_drives_the_closed_loop_in_real_time():
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent / "examples" / "hardware_loop.py"
    result = subprocess.run([sys.executable, str(path), "--duration", "1"], capture_output=True,
                            text=True, timeout=300)  # fmt: skip
    assert result.returncode == 0, result.stderr
    found = re.search(
        r"planar3r at 1000 Hz for 1 s \(1000 steps\): control latency p50 (\d+) us, p99 (\d+) us, "
        r"max \d+ us; deadline misses (\d+) \([\d.]+ %\); tracking error over the last second: "
        r"RMS ([\d.]+) mm",
        result.stdout,
    )
    assert found, result.stdout
    p50, p99, misses, rms = (float(v) for v in found.groups())
    assert 0 < p50 <= p99 and 0 <= misses <= 1000
    # the same loop and plant as simulate: the same tracking, whatever the wall clock did
    log = replace(default_scenario(), duration=1.0).run()
    window = log.t < 1.0 - 1e-9
    simulated = np.sqrt(np.mean(np.sum(log.e[window] ** 2, axis=1))) * 1e3
    assert rms == pytest.approx(simulated, abs=0.006)
    bad = subprocess.run([sys.executable, str(path), "--robot", "no_such_arm"],
                         capture_output=True, text=True, timeout=300)  # fmt: skip
    assert bad.returncode == 1 and bad.stderr.count("\n") == 1 and "no_such_arm" in bad.stderr


def test_cli_compares_both_strategies(tmp_path):
    out = tmp_path / "both"
    code = main(["run", "--strategy", "both", "--duration", "0.5", "--out", str(out), "--quiet"])
    assert code == 0
    assert (out / "omega_comparison.png").is_file()
    assert (out / "augmented" / "h.png").is_file() and (out / "cartesian" / "log.npz").is_file()
    augmented = SimulationLog.load(out / "augmented" / "log")
    assert augmented.h.shape == (501, 1)
    assert augmented.metadata["task"]["kind"] == "augmented"
    assert SimulationLog.load(out / "cartesian" / "log").h is None


def test_scenario_file_selects_strategy_2(tmp_path):
    path = tmp_path / "s2.toml"
    path.write_text('[strategy]\nkind = "augmented"\ncriterion = "joint_limits"\nkv = 8.0\n')
    scenario = load_scenario(path)
    prepared = scenario.prepare()
    assert prepared.task.dimension == 3 and prepared.task.tool_dimension == 2
    assert prepared.controller.gains.h_kv == 8.0 and prepared.controller.gains.h_lam == 5.0
    np.testing.assert_array_equal(prepared.controller.kv, [20.0, 20.0, 8.0])
    assert type(prepared.task.criterion).__name__ == "JointLimits"


def test_unknown_strategy_and_criterion(tmp_path):
    for text, message in (
        (
            '[strategy]\nkind = "nullspace"',
            r"strategy.kind: unknown 'nullspace'; valid: auto, cartesian, augmented",
        ),
        (
            '[strategy]\nkind = "augmented"\ncriterion = "energy"',
            r"strategy.criterion: unknown 'energy'",
        ),
        ('[strategy]\nkind = "augmented"\ngain = 2', r"\[strategy\]: unknown key 'gain'"),
    ):
        path = tmp_path / "bad.toml"
        path.write_text(text)
        with pytest.raises(ConfigurationError, match=message):
            load_scenario(path).task()


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('[robot]\nq0 = "abc"', r"robot\.q0: must be a list of numbers, got 'abc'"),
        (
            '[simulation]\nduration = "2"',
            r"simulation\.duration: must be a number, got '2'",
        ),
        (
            '[controller]\nadaptation = "false"',
            r"controller.adaptation: must be true or false, got 'false'",
        ),
        ('robot = "panda"', r"\[robot\]: must be a table of keys, got 'panda'"),
        (
            '[trajectory]\nradius = "x"',
            r'trajectory\.radius: must be a number or "auto", got \'x\'',
        ),
    ],
)
def test_scenario_values_of_the_wrong_type(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigurationError, match=message):
        load_scenario(path)


def test_a_named_arm_in_a_scenario_file_starts_from_its_preset(tmp_path):
    path = tmp_path / "xarm.toml"
    path.write_text('[robot]\nname = "xarm7"\n')
    scenario = load_scenario(path)
    assert scenario.gain_mode == "auto" and scenario.trajectory["u"] == [1.0, 0.0, 0.0]
    assert scenario.prepare().integrator == "implicit"  # the URDF's friction is too stiff for RK4


def test_locking_the_catalogs_own_joints_keeps_its_start_posture():
    from nnac import Robot

    default = Robot.load("panda")
    explicit = Robot.load(
        "panda", locked_joints={"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}
    )
    np.testing.assert_array_equal(explicit.start_posture, default.start_posture)


def test_cli_errors_on_output_paths_and_speed_are_one_line(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert main(["run", "--out", str(blocker), "--duration", "0.1"]) == 2
    assert capsys.readouterr().err == (
        f"nnac: error: --out: cannot use {blocker} as a results folder: File exists\n"
    )
    assert main(["run", "--speed", "0", "--duration", "0.1", "--out", str(tmp_path / "o")]) == 2
    assert "nnac: error: --speed: must be > 0" in capsys.readouterr().err


def test_a_damaged_log_is_a_clear_error(tmp_path):
    (tmp_path / "log.npz").write_bytes(b"PK\x03\x04 not really a zip")
    with pytest.raises(NnacError, match=r"not a readable nnac log"):
        SimulationLog.load(tmp_path / "log.npz")


def test_the_disturbance_table_reaches_the_plant_and_is_checked():
    from nnac.setup.overrides import apply_overrides
    from nnac.setup.presets import scenario_for

    base = apply_overrides(scenario_for("planar3r"), {"simulation": {"duration": 1.0}})
    plain = base.run()
    heavy = apply_overrides(base, {"disturbance": {"payload_kg": 0.5, "payload_time": 0.5}}).run()
    noisy = apply_overrides(base, {"disturbance": {"velocity_noise": 0.01}}).run()
    half = plain.t <= 0.5
    assert np.array_equal(heavy.q[half], plain.q[half])  # nothing before the payload comes
    assert not np.array_equal(heavy.q, plain.q) and not np.array_equal(noisy.q, plain.q)
    for key, value, message in (("payload_kg", -0.5, "must be >= 0 kg"),
                                ("velocity_noise", float("nan"), "must be >= 0 rad/s")):  # fmt: skip
        scenario = apply_overrides(base, {"disturbance": {key: value}})
        with pytest.raises(ConfigurationError, match=f"disturbance.{key}: {message}"):
            scenario.prepare()


def test_log_rows_are_written_alike_compiled_or_not():
    """LogRecorder.record writes a row of arrays in one compiled call, and vectors of other types
    (a list, a strided view) through numpy: the rows are the same; a vector of the wrong
    size is refused, not written past."""
    from nnac.sim.log_recorder import NOTHING, LogRecorder

    rng = np.random.default_rng(3)
    fields = {"e": 2, "norm": None}
    compiled, converted = (LogRecorder(4, 3, 2, fields, {"h": 1}) for _ in range(2))
    q, qd, tau = rng.normal(size=(3, 3))
    x, xd = rng.normal(size=(2, 3))  # three rows, of which the log keeps the tool's two
    diagnostics, task = rng.normal(size=3), rng.normal(size=1)
    compiled.record(2, q, qd, x, xd, tau, True, task, diagnostics)
    strided = np.repeat(qd, 2)[::2]  # float64, not contiguous
    converted.record(2, list(q), strided, x, xd, tau, True,
                     list(task), list(diagnostics))  # fmt: skip
    for name in ("q", "qd", "x", "xd", "tau", "task", "diagnostics", "saturated"):
        np.testing.assert_array_equal(getattr(compiled, name)[2], getattr(converted, name)[2])
    np.testing.assert_array_equal(compiled.x[2], x[:2])
    np.testing.assert_array_equal(compiled.diagnostics[2], diagnostics)
    with pytest.raises(ValueError):
        compiled.record(3, q[:2], qd, x, xd, tau, False, task, diagnostics)
    with pytest.raises(ValueError):
        LogRecorder(4, 3, 2, {}, {}).record(1, q, qd, x, xd, tau, False, NOTHING, diagnostics)
