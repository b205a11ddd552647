"""The neural controller against what users would pick instead, on one scenario.

``nnac compare`` runs the neural controller (strategies 1 and 2) and four baselines on the same
arm, trajectory and plant, and writes one table (markdown and CSV) and one figure. With
``disturbance=True`` every run gets a 1 kg payload on the tool at t = 10 s (the plant changes, not
the controller) and white noise on the measured q̇.
"""

from __future__ import annotations

import csv
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from nnac.atomic import AtomicFile
from nnac.checks import checked_path
from nnac.control.controllers import Controller
from nnac.control.controllers.osc import OperationalSpaceController
from nnac.control.controllers.pd import CartesianPD
from nnac.control.controllers.pd_gravity import PDGravity
from nnac.control.controllers.slotine_li import SlotineLi
from nnac.output.plots import save_figure
from nnac.setup.scenario import Scenario
from nnac.sim.closest_approach import attach_clearance
from nnac.sim.log import SimulationLog, window_words
from nnac.sim.plants import make_plant
from nnac.sim.sensors import Sensor, VelocityNoise
from nnac.sim.simulation import simulate

#: Velocity noise of the disturbance scenario [rad/s], and the payload [kg] and its time [s].
NOISE_STD = 0.01
PAYLOAD_MASS = 1.0
PAYLOAD_TIME = 10.0
#: The error band whose settling time the table reports [m].
BAND = 5e-3


@dataclass(frozen=True)
class Entry:
    """One controller of the comparison: a name, and how to run it."""

    name: str
    strategy: str  # the scenario strategy its task uses
    make: object  # robot -> Controller, or None for the scenario's neural controller


def entries() -> list[Entry]:
    """Every controller compared, in table order."""
    return [
        Entry("neural, strategy 1 (paper)", "cartesian", None),
        Entry("neural, strategy 2 (paper)", "augmented", None),
        Entry("Cartesian PD, no model", "cartesian", lambda robot: CartesianPD()),
        Entry("PD + exact gravity", "cartesian", lambda robot: PDGravity(robot)),
        Entry("OSC, exact model", "cartesian", lambda robot: OperationalSpaceController(robot)),
        Entry("Slotine–Li, masses +50 %", "cartesian", lambda robot: SlotineLi(robot)),
    ]


def settling_time(log: SimulationLog, band: float = BAND) -> float:
    """The time after which ‖e‖ stays within ``band`` [s]; inf if it never does."""
    outside = np.flatnonzero(np.linalg.norm(log.e, axis=1) > band)
    if outside.size == 0:
        return 0.0
    if outside[-1] == log.t.size - 1:
        return float("inf")
    return float(log.t[outside[-1] + 1])


def run_entry(
    entry: Entry, scenario: Scenario, disturbance: bool, snapshot_every: float | None = None
):
    """Simulate one controller; returns (log, controller, task, wall time [s])."""
    scenario = scenario.with_strategy(entry.strategy)
    prepared = scenario.prepare()  # the same posture, path, task and plant for every controller
    robot = prepared.robot
    controller: Controller = prepared.controller if entry.make is None else entry.make(robot)
    plant = make_plant(
        robot,
        scenario.period,
        scenario.plant,
        integrator=prepared.integrator,
        substeps=scenario.substeps,
        payload_mass=PAYLOAD_MASS if disturbance else 0.0,
        payload_time=PAYLOAD_TIME,
    )
    start = time.perf_counter()
    log = simulate(
        prepared.task, controller, prepared.q0, duration=scenario.duration,
        period=scenario.period, plant=plant,
        sensor=VelocityNoise(NOISE_STD) if disturbance else Sensor(),
        snapshot_every=snapshot_every, metadata={"controller_name": entry.name},
    )  # fmt: skip
    wall = time.perf_counter() - start
    attach_clearance(log, robot, scenario.obstacles, getattr(prepared.task, "criterion", None))
    return log, controller, prepared.task, wall


def metrics(log: SimulationLog, wall: float, criterion) -> dict[str, float]:
    """The table's columns for one run."""
    error = np.linalg.norm(log.e, axis=1)
    log.attach_criterion(criterion)
    omega = log.omega
    orientation = log.rms_orientation_error(5.0)
    turn = {} if orientation is None else {"rms_orientation_last_5s_deg": np.degrees(orientation)}
    return {
        "rms_error_last_5s_mm": log.rms_error(5.0) * 1e3,
        **turn,
        "peak_error_mm": float(error.max()) * 1e3,
        "peak_torque_Nm": float(np.abs(log.tau).max()),
        "rms_torque_Nm": float(np.sqrt(np.mean(np.sum(log.tau**2, axis=1)))),
        "mean_omega": float(omega.mean()),
        "settling_time_5mm_s": settling_time(log),
        "wall_s_per_sim_s": wall / log.duration,
    }


#: The table's column headers by key; "last 5 s" reads "whole 3 s run" in the table of a 3 s run
#: (the keys, which table.csv keeps, are the same whatever the run's length).
COLUMNS = {
    "rms_error_last_5s_mm": "RMS error, last 5 s [mm]",
    "rms_orientation_last_5s_deg": "RMS orientation error, last 5 s [°]",
    "peak_error_mm": "peak error [mm]",
    "peak_torque_Nm": "peak \\|τ\\| [N·m]",
    "rms_torque_Nm": "RMS ‖τ‖ [N·m]",
    "mean_omega": "mean Ω",
    "settling_time_5mm_s": "stays within 5 mm after [s]",
    "wall_s_per_sim_s": "wall s per sim s",
}


def _cell(key: str, value: float) -> str:
    if not np.isfinite(value):
        return "never"
    if key in ("rms_error_last_5s_mm", "peak_error_mm"):
        return f"{value:.3g}"
    return f"{value:.3f}" if key == "wall_s_per_sim_s" else f"{value:.3g}"


def compare(scenario: Scenario, folder: Path, disturbance: bool = False) -> list[dict]:
    """Run every :func:`entries` controller on ``scenario`` and write table.md, table.csv, figure.png.

    Strategy 2 is left out on an arm with no redundancy for the task (n = m: a pose task on a
    6-joint arm). A pose task adds the orientation error's column and panel.

    Returns:
        One dict of metrics per controller (with its ``name``), in table order.
    """
    folder = checked_path(folder, "--out")
    folder.mkdir(parents=True, exist_ok=True)
    robot = scenario.robot()
    criterion = scenario.criterion(robot)
    rows, logs = [], {}
    for entry in entries():
        if entry.strategy == "augmented" and robot.n <= robot.m:
            continue
        log, _, _, wall = run_entry(entry, scenario, disturbance)
        logs[entry.name] = log
        rows.append({"name": entry.name, **metrics(log, wall, criterion)})
    window = window_words(next(iter(logs.values())).duration)  # a run under 5 s: its whole length
    columns = {key: title.replace("last 5 s", window) for key, title in COLUMNS.items()
               if key in rows[0]}  # fmt: skip
    header = "| controller | " + " | ".join(columns.values()) + " |"
    lines = [header, "|---" * (len(columns) + 1) + "|"]
    for row in rows:
        lines.append(f"| {row['name']} | " + " | ".join(_cell(k, row[k]) for k in columns) + " |")
    with AtomicFile(folder / "table.md", "w", encoding="utf-8") as handle:
        handle.write("\n".join(lines) + "\n")
    with AtomicFile(folder / "table.csv", "w", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=["name", *columns])
        writer.writeheader()
        writer.writerows(rows)
    _error_figure(logs, scenario, disturbance, folder / "figure.png")
    return rows


def _error_figure(logs: dict, scenario: Scenario, disturbance: bool, path: Path) -> None:
    """‖x − x_d‖ of every run over time (and a pose task's orientation error beside it)."""
    pose = next(iter(logs.values())).e_orientation is not None
    figure = Figure(figsize=(12, 4) if pose else (8, 4))
    axes = figure.subplots(1, 2) if pose else [figure.subplots()]
    for name, log in logs.items():
        axes[0].semilogy(log.t, np.maximum(np.linalg.norm(log.e, axis=1), 1e-7), lw=0.8,
                         label=name)  # fmt: skip
        if pose:
            angle = np.degrees(np.linalg.norm(log.e_orientation, axis=1))
            axes[1].semilogy(log.t, np.maximum(angle, 1e-6), lw=0.8, label=name)
    axes[0].set_ylabel("‖x − x_d‖ [m]")
    if pose:
        axes[1].set_ylabel("‖log₃(R R_dᵀ)‖ [°]")
    title = "payload of 1 kg at t = 10 s, q̇ noise 0.01 rad/s" if disturbance else "no disturbance"
    for ax in axes:
        if disturbance:
            ax.axvline(PAYLOAD_TIME, color="k", lw=0.6, ls=":")
        ax.set_xlabel("t [s]")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, loc="lower right")
    axes[0].set_title(f"Tracking error, {scenario.robot_name}, {title}")
    if pose:
        axes[1].set_title("Orientation error")
    figure.tight_layout()
    save_figure(figure, path)


def learned_model_figure(scenario: Scenario, path: Path) -> dict[str, float]:
    """Plot ‖M̂* − M*‖/‖M*‖ and ‖Ĥ* − H*‖/‖H*‖ for both strategies; return their last-5 s means."""
    from nnac.output.diagnostics import learned_model_errors

    figure = Figure(figsize=(9, 3.5))
    axes = figure.subplots(1, 2)
    summary = {}
    for entry, style in zip(entries()[:2], ("--", "-")):
        log, controller, task, _ = run_entry(entry, replace(scenario), False, snapshot_every=0.1)
        errors = learned_model_errors(log, task, controller.shape)
        late = errors.t >= errors.t[-1] - 5.0
        label = (
            "strategy 1 (vs Khatib Λ, p)"
            if entry.strategy == "cartesian"
            else "strategy 2 (vs M*, H*)"
        )
        axes[0].plot(errors.t, errors.inertia, style, label=label)
        axes[1].plot(errors.t, errors.bias, style, label=label)
        summary[f"{entry.strategy}_inertia"] = float(errors.inertia[late].mean())
        summary[f"{entry.strategy}_bias"] = float(errors.bias[late].mean())
    axes[0].set_title("‖M̂* − M*‖ / ‖M*‖")
    axes[1].set_title("‖Ĥ* − H*‖ / ‖H*‖")
    for ax in axes:
        ax.set_xlabel("t [s]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    figure.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    save_figure(figure, path)
    return summary
