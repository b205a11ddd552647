"""The simulated run: a :class:`~nnac.control.loop.ClosedLoop` with a plant behind it, and its log.

Digital control as on a real arm: at each control instant t_k = k·dt the loop reads q, q̇ (through a
:class:`~nnac.sim.sensors.Sensor`) and the task signals, its torque is held over [t_k, t_k+1), and the
plant (:class:`~nnac.sim.plant.Plant`) is integrated with Pinocchio's ABA. Data flows one way:
robot → task signals → controller → τ → plant → log.
"""

from __future__ import annotations

import sys
import time as wallclock

import numpy as np

from nnac._fast import state_health
from nnac.checks import positive
from nnac.control.controllers.base import Adaptive, Controller, Diagnosed
from nnac.control.loop import ClosedLoop
from nnac.exceptions import (
    ConfigurationError,
    ControlLoopError,
    SimulationDivergedError,
    ViewerStoppedError,
)
from nnac.model.ground_truth import GroundTruth
from nnac.model.manipulability import manipulability
from nnac.model.reach import reach
from nnac.sim.log import SimulationLog
from nnac.sim.log_recorder import NOTHING, LogRecorder, field_width
from nnac.sim.observer import Observer
from nnac.sim.plant import Plant
from nnac.sim.plants import SimulatedPlant
from nnac.sim.sensors import Sensor
from nnac.sim.verdict import degradations
from nnac.tasks.cartesian import Logged, Task

#: A joint speed beyond this is taken as a runaway, not a motion [rad/s].
RUNAWAY_SPEED = 1.0e3
#: The most memory a run's log may take by default [bytes] (``nnac run --max-log-gb``).
LOG_BUDGET = 4 * 2**30


def simulate(
    task: Task,
    controller: Controller,
    q0,
    qd0=None,
    *,
    duration: float = 20.0,
    period: float = 1e-3,
    plant: SimulatedPlant | None = None,
    sensor: Sensor | None = None,
    observer: Observer | None = None,
    snapshot_every: float | None = None,
    limit_effort: bool = True,
    progress: bool = False,
    metadata: dict | None = None,
    log_budget: float = LOG_BUDGET,
) -> SimulationLog:
    """Run the closed loop on a simulated arm and return its log.

    Args:
        task: What is controlled and its desired trajectory.
        controller: Any :class:`~nnac.control.controllers.Controller`; it is reset for this run.
        q0: Initial joint positions [rad], (n,).  qd0: initial velocities [rad/s] (zero).
        duration: Simulated time [s], > 0.  period: control period dt [s], > 0.
        plant: The simulated arm (:class:`~nnac.sim.plants.SimulatedPlant`: Pinocchio's or
            MuJoCo's; by default Pinocchio's RK4 at ``period``, on the dynamics rebuilt from the
            task's URDF); its period must be ``period``. Its nominal dynamics also give the
            loop-stiffness check at the reset its M(q0): the task and controller have none.
        sensor: What the controller measures (the true state by default).
        observer: Watches the run as it goes (a live viewer: :meth:`nnac.viewer.meshcat_viewer.Viewer.observer`).
        snapshot_every: Record the controller's learnt state every this many seconds [s]
            (for an :class:`~nnac.control.controllers.Adaptive` controller).
        limit_effort: Clip τ to the URDF's effort limits (counted in the log).
        progress: The run's progress on stderr: a bar on a terminal, a whole line at each tenth
            of the run in a file or a pipe (no carriage return there).
        metadata: Extra entries for the log's metadata.
        log_budget: The most memory the log may take [bytes]; a longer run is refused before
            anything is allocated.

    Returns:
        The log (its metadata's ``mean_manipulability`` [m^p]: the mean of Yoshikawa's
        w = √det(J_p J_pᵀ) of the task's position rows over the logged q, computed after the loop,
        :func:`nnac.model.manipulability.manipulability`); ``status`` is ``"interrupted"`` if
        Ctrl-C (or SIGTERM, SIGHUP under ``nnac``) stopped the run (the log keeps what ran), ``"degraded"`` if it ended unhealthy
        (:mod:`nnac.sim.verdict`; the reasons in ``metadata["verdict"]``), else ``"complete"``.

    Raises:
        SimulationDivergedError: a non-finite or runaway state or torque, or a task or controller
            that refused mid-run; its ``log`` holds the run up to the last finite step.
        ViewerStoppedError: the observer failed with ``errors="stop"``; its ``log`` holds the run.
        ConfigurationError / ShapeError / TrajectoryError: for bad input, before the run starts.
    """
    robot = task.robot
    q0 = robot.check_configuration(q0, "q0")
    qd0 = np.zeros(robot.n) if qd0 is None else robot.check_configuration(qd0, "qd0")
    steps = run_steps(duration, period)
    plant = plant or Plant(GroundTruth.of(robot), period)
    if plant.period != period:
        raise ConfigurationError(
            "plant", f"its period {plant.period} s is not the run's {period} s"
        )
    if snapshot_every is not None and not isinstance(controller, Adaptive):
        raise ConfigurationError("snapshot_every", f"{type(controller).__name__} does not learn")
    plant.check_integrator(q0)
    sensor = sensor or Sensor()
    sensor.reset(robot.n)
    loop = ClosedLoop(task, controller, period, limit_effort=limit_effort, sample_budget=log_budget)
    loop.reset(q0, horizon=duration, dynamics=plant.dynamics)
    if observer is not None:
        observer.start(period)
    fields = controller.diagnostic_fields() if isinstance(controller, Diagnosed) else {}
    task_fields = task.log_fields() if isinstance(task, Logged) else {}
    check_log_memory(steps, robot.n, task.tool_dimension, fields, task_fields, log_budget)
    record = LogRecorder(steps, robot.n, task.tool_dimension, fields, task_fields)
    snap_every = 0 if snapshot_every is None else max(1, round(snapshot_every / period))
    start = wallclock.perf_counter()
    rows, status, failure = _run(loop, plant, sensor, record, observer, q0, qd0, steps,
                                 snap_every, _Progress(duration, steps, progress))  # fmt: skip
    info = _metadata(task, controller, plant, sensor, q0, duration, period, loop)
    info.update(wall_time_s=wallclock.perf_counter() - start, **(metadata or {}))
    log = record.log(np.arange(steps + 1) * period, rows, status, info)
    # a diagnostic from the logged q, after the loop (its cost is not the loop's wall time)
    w = manipulability(getattr(robot, "task_kinematics", robot), log.q)
    log.metadata["mean_manipulability"] = float(w.mean())
    if failure is not None:
        log.status = "diverged"
        failure.log = log
        raise failure
    if observer is not None and observer.failure is not None:
        raise ViewerStoppedError(log, observer.failure)
    if log.status == "complete":
        free = task.tool_dimension == task.dimension < robot.n  # strategy 1, redundant arm
        reasons = degradations(log, reach(robot)[1], robot, self_motion_free=free)
        if reasons:
            log.status, log.metadata["verdict"] = "degraded", reasons
    return log


def check_log_memory(steps, n, tool, fields, task_fields, budget: float) -> None:
    """Refuse a run whose log would take more than ``budget`` bytes (before allocating it).

    Raises:
        ConfigurationError: with the figure, and what to change.
    """
    row = 8 * (3 * n + 2 * tool + field_width(fields) + field_width(task_fields) + 1) + 2
    needed = (steps + 1) * row
    if not needed <= budget:
        raise ConfigurationError(
            "duration",
            f"{steps + 1:.3g} log rows of {row} bytes would need {needed / 2**30:.3g} GiB, over "
            f"the log's budget of {budget / 2**30:.3g} GiB: shorten --duration, lengthen --period, "
            "or raise --max-log-gb",
        )


def _run(loop, plant, sensor, record, observer, q, qd, steps, snap_every, bar):
    """The loop itself: returns (complete rows, status, SimulationDivergedError or None)."""
    period = loop.period
    task, controller = loop.task, loop.controller
    diagnosed, logged = bool(record.diagnostic_fields), bool(record.task_fields)
    done, k = 0, 0
    try:
        for k in range(steps + 1):
            if snap_every and k % snap_every == 0:
                record.snapshot_t.append(k * period)
                record.snapshot_state.append(controller.state())
            tau = loop.step(*sensor.read(q, qd))
            signals = loop.signals
            record.record(k, q, qd, signals.x, signals.xd, tau, loop.saturated,
                          task.log_vector if logged else NOTHING,
                          controller.diagnostic_vector if diagnosed else NOTHING)  # fmt: skip
            done = k + 1
            shown = observer is None or not observer.due(k)
            if not (shown or observer.notify(k * period, q, record.task_values(k))):
                return done, "interrupted", None
            if k == bar.next_step:
                bar.update(k)
            if k == steps:
                break
            q, qd = plant.step(q, qd, tau, k * period)
            record.stopped[k + 1] = plant.stopped
            health = state_health(q, qd, RUNAWAY_SPEED)
            if health:
                what = ("the joint state became non-finite" if health == 1
                        else f"a joint speed exceeded {RUNAWAY_SPEED:g} rad/s")  # fmt: skip
                return done, "diverged", SimulationDivergedError((k + 1) * period,
                                                                 loop.diagnose(what))  # fmt: skip
    except KeyboardInterrupt:
        return done, "interrupted", None
    except ControlLoopError as error:  # the task or controller failed or refused: keep what ran
        return done, "diverged", SimulationDivergedError(error.time, error.cause)
    finally:
        bar.close()
    return done, "complete", None


def run_steps(duration, period) -> int:
    """The control periods in a run of ``duration`` [s] at ``period`` [s], both checked.

    Raises:
        ConfigurationError: a duration or period that is not finite and > 0, or a period longer
            than the run.
    """
    duration, period = positive(duration, "duration", "s"), positive(period, "period", "s")
    if period > duration:
        raise ConfigurationError("period", f"{period} s is longer than the run ({duration} s)")
    return round(duration / period)


def _metadata(task, controller, plant, sensor, q0, duration, period, loop) -> dict:
    robot = task.robot
    info = {
        "robot": robot.name,
        "urdf": str(robot.urdf_path.resolve()),
        "tool_frame": robot.tool_frame,
        "axes": robot.axes,
        "orientation": robot.orientation,
        "position_rows": robot.position_rows,
        "joint_names": list(robot.joint_names),
        "q0": q0.tolist(),
        "duration_s": duration,
        "period_s": period,
        "plant": getattr(plant, "engine", "pinocchio"),
        "integrator": plant.integrator,
        "substeps": plant.substeps,
        "joint_stops": plant.joint_stops,
        "sensor": sensor.to_dict(),
        "task": task.to_dict(),
        "controller": controller.to_dict(),
    }
    if loop.stiffness is not None:
        info["loop_rate_per_s"] = loop.stiffness.rate
    return info


class _Progress:
    """The run's progress on stderr: on a terminal, a bar rewritten in place (``\\r``) about every
    hundredth of the run; off one (a file, a pipe: a log), a whole line at each tenth and no
    carriage return. Disabled, it writes nothing.

    The loop calls :meth:`update` when its step reaches :attr:`next_step` (one comparison a step).
    """

    def __init__(self, total_time: float, steps: int, enabled: bool, stream=None):
        self.total, self.steps, self.enabled = total_time, max(int(steps), 1), enabled
        self.stream = sys.stderr if stream is None else stream
        isatty = getattr(self.stream, "isatty", None)
        self.terminal = bool(isatty()) if callable(isatty) else False
        self.start = wallclock.perf_counter()
        self.shown, self.tenth = False, 0
        self.next_step = self._following(0) if enabled else -1  # -1: never reached

    def _following(self, k: int) -> int:
        if self.terminal:
            return min(k + max(1, self.steps // 100), self.steps)
        step = k
        while step <= k and self.tenth < 10:  # a run of fewer than 10 steps: skip shared tenths
            self.tenth += 1
            step = -(-self.tenth * self.steps // 10)  # the first step at or past the tenth
        return step

    def update(self, k: int) -> None:
        """Show the run at step ``k`` of :attr:`steps` and set the next step to show."""
        if not self.enabled:
            return
        sim_time = k * self.total / self.steps
        elapsed = wallclock.perf_counter() - self.start
        fraction = min(k / self.steps, 1.0)
        if self.terminal:
            bar = "#" * int(30 * fraction)
            self.stream.write(f"\r  [{bar:<30}] {sim_time:7.2f}/{self.total:.2f} s sim, "
                              f"{elapsed:5.1f} s wall")  # fmt: skip
        else:
            self.stream.write(f"nnac: {100 * fraction:3.0f} %, {sim_time:.2f}/{self.total:.2f} s "
                              f"sim, {elapsed:.1f} s wall\n")  # fmt: skip
        self.stream.flush()
        self.shown = True
        self.next_step = self._following(k) if k < self.steps else -1

    def close(self) -> None:
        """End the bar's line (on a terminal: the next output starts on a line of its own)."""
        if self.shown and self.terminal:
            self.stream.write("\n")
            self.stream.flush()
