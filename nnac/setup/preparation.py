"""From a scenario to a run that is ready to start: every piece built, every check made, nothing simulated.

:func:`prepare` turns a :class:`nnac.setup.scenario.Scenario` into a :class:`PreparedRun`: the start
posture, the path, the task, the gains (the paper's or derived, :mod:`nnac.setup.tuning`), the controller and
the plant. Before anything is simulated it refuses what cannot work, with the joint and the figure:

* gravity at the start, or along the path, beyond :data:`GRAVITY_LIMIT` of a joint's effort limit
  (the arm cannot hold itself with a margin for control);
* a path the arm cannot follow (:func:`nnac.setup.placement.check_path`);
* gains the digital loop cannot hold (:meth:`nnac.control.loop.ClosedLoop.reset`, which resets the
  task and the controller and checks them as every run does).

It warns where the URDF gives no effort limit (torques are then not clipped) or no position range,
and where a given path passes near a singularity or past a joint limit. ``nnac run --strategy both``
prepares both strategies before it runs either.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field, replace

import numpy as np

from nnac.checks import non_negative, positive, shown
from nnac.control.controllers import NeuralAdaptiveController
from nnac.control.loop import ClosedLoop
from nnac.exceptions import (
    ConfigurationError,
    EffortLimitError,
    NnacWarning,
    PathOutOfReachError,
    SimulationDivergedError,
    ViewerStoppedError,
)
from nnac.model.collision import CollisionModel, check_start_clear
from nnac.model.obstacles import check_obstacles
from nnac.model.posture import StartPosture, describe_posture
from nnac.model.robot import Robot
from nnac.model.singularity import refuse_singular
from nnac.setup.criterion_choice import criterion_notes
from nnac.setup.placement import PathCheck, check_path
from nnac.setup.preparation_warnings import (
    warn_about_friction,
    warn_about_limits,
    warn_about_the_self_motion,
)
from nnac.setup.row_wording import KV_UNITS, per_row
from nnac.setup.tuning import Tuning, tune
from nnac.sim.closest_approach import attach_clearance
from nnac.sim.log import SimulationLog
from nnac.sim.observer import Observer
from nnac.sim.plant import Plant
from nnac.sim.plants import SimulatedPlant, make_plant, resolve_engine_integrator
from nnac.sim.sensors import Sensor, VelocityNoise
from nnac.sim.simulation import check_log_memory, run_steps, simulate
from nnac.tasks.augmented import AugmentedTask
from nnac.tasks.cartesian import CartesianTask, Task, check_reachable
from nnac.trajectories import Trajectory

#: Gravity torque, as a share of a joint's effort limit, above which a run is refused.
GRAVITY_LIMIT = 0.9


@dataclass
class PreparedRun:
    """A scenario built and checked, ready to simulate (or to drive a real arm's loop).

    Attributes:
        scenario: What was asked for.
        robot: The arm.  q0: the start posture [rad], (n,).
        start: The start posture's figures (σ_min, limit margins, gravity shares).
        trajectory: The desired tool path.  path: what following it offline found.
        task: The task of the scenario's strategy.  controller: the neural controller.
        integrator: The plant's integrator (``"auto"`` resolved).
        tuning: The derived gains and their figures, or None with the paper's gains.
        notes: One-line remarks for the user (chosen posture, locked joints, derived gains).
    """

    scenario: object
    robot: Robot
    q0: np.ndarray
    start: StartPosture
    trajectory: Trajectory
    path: PathCheck
    task: Task
    controller: NeuralAdaptiveController
    integrator: str
    tuning: Tuning | None = None
    notes: list[str] = field(default_factory=list)

    def plant(self) -> SimulatedPlant:
        """The simulated arm for this run, on the scenario's engine (:func:`nnac.sim.plants.make_plant`)."""
        scenario = self.scenario
        return make_plant(self.robot, scenario.period, scenario.plant, integrator=self.integrator,
                          substeps=scenario.substeps, joint_stops=scenario.joint_stops,
                          payload_mass=scenario.payload_kg, payload_time=scenario.payload_time)  # fmt: skip

    def sensor(self) -> Sensor:
        """What the controller measures: the true state, or q̇ with the scenario's noise."""
        noise = self.scenario.velocity_noise
        return VelocityNoise(noise) if noise else Sensor()

    def loop(self, *, limit_effort: bool = True) -> ClosedLoop:
        """The prepared task and controller as a :class:`~nnac.control.loop.ClosedLoop` at the scenario's
        period, for a loop the user drives (call ``reset(self.q0)`` first)."""
        return ClosedLoop(
            self.task, self.controller, self.scenario.period, limit_effort=limit_effort
        )

    def metadata(self) -> dict:
        """What the log keeps of the preparation: the scenario, the start, the path, the tuning."""
        start = self.start
        info = {
            "scenario": self.scenario.to_dict(),
            "start_posture": {
                "q0": self.q0.tolist(),
                "sigma_min_m_per_rad": start.sigma_min,
                "gravity_share": start.gravity_share.tolist(),
            },
            "path": {
                "sigma_min_m_per_rad": self.path.sigma_min,
                "reach_margin_m": self.path.reach_margin,
                "gravity_share": self.path.gravity_share,
            },
            "auto_locked": self.robot.auto_locked,
        }
        if self.tuning is not None:
            info["tuning"] = {**self.tuning.report, "gains": self.controller.gains.to_dict()}
            if self.tuning.h_scale is not None:
                info["tuning"]["h_scale"] = self.task.scale
        return info

    def run(
        self,
        progress: bool = False,
        limit_effort: bool = True,
        observer: Observer | None = None,
    ) -> SimulationLog:
        """Simulate the prepared run (see :func:`nnac.sim.simulation.simulate`).

        The log's Ω is the scenario's criterion, for strategy 1 too (evaluated along the run).

        Raises:
            SimulationDivergedError, ViewerStoppedError: with the log up to the stop.
        """
        scenario = self.scenario
        criterion = scenario.criterion(self.robot, self.q0)
        acting = getattr(self.task, "criterion", None)  # strategy 2's; strategy 1 acts on none
        try:
            log = simulate(
                self.task, self.controller, self.q0, duration=scenario.duration,
                period=scenario.period, plant=self.plant(), sensor=self.sensor(),
                observer=observer,
                limit_effort=limit_effort, progress=progress, metadata=self.metadata(),
                log_budget=scenario.max_log_gb * 2**30,
            )  # fmt: skip
        except (SimulationDivergedError, ViewerStoppedError) as error:
            error.log.attach_criterion(criterion)
            attach_clearance(error.log, self.robot, scenario.obstacles, acting)
            raise
        log.attach_criterion(criterion)
        attach_clearance(log, self.robot, scenario.obstacles, acting)
        return log


def check_run_size(scenario, robot: Robot) -> None:
    """Refuse a duration or period that is not a finite positive number of seconds, and a run whose
    log would exceed the scenario's memory budget — before anything is sampled or allocated.

    Raises:
        ConfigurationError: naming the value, or the memory figure and what changes it.
    """
    for name in ("duration", "period"):
        value = getattr(scenario, name)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigurationError(name, f"must be a number of seconds, got {shown(value)}")
    steps = run_steps(scenario.duration, scenario.period)
    budget = positive(scenario.max_log_gb, "max_log_gb", "GiB")
    dimension = robot.n if scenario.strategy_choice(robot)[0] == "augmented" else robot.m
    task_fields = {"h": robot.n - robot.m, "criterion": None} if dimension > robot.m else {}
    check_log_memory(steps, robot.n, robot.m, {"esu": 3 * dimension, "theta": None},
                     task_fields, budget * 2**30)  # fmt: skip


def check_gravity(robot: Robot, share: np.ndarray, where: str) -> None:
    """Refuse a posture whose gravity torque needs more than :data:`GRAVITY_LIMIT` of an effort limit.

    Args:
        share: |g_j| / effort limit per joint, (n,).
        where: Where the posture is, for the message ("at the start posture").

    Raises:
        EffortLimitError: naming the joint, the torque it needs and its limit.
    """
    joint = int(np.argmax(share))
    if share[joint] > GRAVITY_LIMIT:
        torque = share[joint] * robot.effort_limits[joint]
        raise EffortLimitError(
            f"joint {robot.joint_names[joint]!r} needs {100 * share[joint]:.0f} % of its effort "
            f"limit ({torque:.3g} of {robot.effort_limits[joint]:.3g}) to hold {robot.name} "
            f"against gravity {where}, more than the {100 * GRAVITY_LIMIT:.0f} % that leaves room "
            "to control it; give another start (--q0) or a stronger joint in the URDF",
            robot.joint_names[joint],
            torque,
            robot.effort_limits[joint],
            GRAVITY_LIMIT,
        )


def resolve_integrator(robot: Robot, q0: np.ndarray, period: float, substeps: int, name: str):
    """The integrator to use: ``name``, or for ``"auto"`` rk4 unless the URDF friction is too stiff."""
    if name != "auto":
        return name
    try:
        Plant(robot, period, integrator="rk4", substeps=substeps).check_integrator(q0)
    except ConfigurationError:
        return "implicit"
    return "rk4"


def _check_singular_start(robot: Robot, q0: np.ndarray, start: StartPosture, kind: str) -> None:
    """Refuse a start where J is singular: the tool cannot move along every task axis from there."""
    consequence = (
        f"its null space is not of dimension {robot.n - robot.m}"
        if kind == "augmented"
        else "the tool cannot move along every task axis from there"
    )
    refuse_singular(np.linalg.svd(robot.jacobian(q0), compute_uv=False), "q0",
                    f"is singular at the start q0 = {np.round(q0, 4).tolist()}",
                    f"{consequence}; start from another posture (--q0)", q0)  # fmt: skip


def _check_path(robot: Robot, path: PathCheck, placed: bool) -> None:
    problem = path.problem(robot.start_report().reach)
    tolerance = 1e-4 * robot.start_report().reach
    if path.residual > tolerance:
        raise PathOutOfReachError(
            f"the desired path is out of reach: {problem}", path.residual, tolerance
        )
    if problem is not None and not placed:
        warnings.warn(f"the desired path: {problem}", NnacWarning, stacklevel=3)
    if path.gravity_share > 1.0:
        joint = robot.joint_names.index(path.gravity_joint)
        check_gravity(robot, np.eye(robot.n)[joint] * path.gravity_share, "along the path")


def prepare(scenario, robot: Robot) -> PreparedRun:
    """Build and check every piece of ``scenario`` on ``robot`` (see the module docstring).

    Raises:
        ConfigurationError, TrajectoryError: for what cannot work, before any simulation; among
            them JointLimitError, EffortLimitError, SingularConfigurationError (a start where J
            is singular), StartCollisionError (a start touching an obstacle, whatever the
            criterion) and PathOutOfReachError.
    """
    if not isinstance(robot, Robot):
        raise ConfigurationError("robot", f"must be a nnac.Robot, got {shown(robot)}")
    if not callable(getattr(scenario, "strategy_choice", None)):  # (scenario.py imports this)
        raise ConfigurationError("scenario", f"must be a nnac.Scenario, got {shown(scenario)}")
    kind = scenario.strategy_choice(robot)[0]
    check_run_size(scenario, robot)
    for name, unit in (("payload_kg", "kg"), ("payload_time", "s"), ("velocity_noise", "rad/s")):
        non_negative(getattr(scenario, name), f"disturbance.{name}", unit)
    check_obstacles(scenario.obstacles)
    warn_about_limits(robot)
    q0 = scenario.initial_configuration(robot)
    if scenario.obstacles:  # whatever the criterion: a run from inside one is no motion at all
        check_start_clear(CollisionModel(robot, scenario.obstacles), q0)
    own_start = scenario.q0 is None and scenario.path_start(robot) is None
    start = robot.start_report() if own_start else describe_posture(robot, q0)
    check_gravity(robot, start.gravity_share, "at the start posture")
    if kind == "cartesian" and robot.n > robot.m:
        warn_about_the_self_motion(robot, start, scenario.gain_mode != "auto")
    if np.any(robot.coulomb_friction):
        warn_about_friction(robot)
    _check_singular_start(robot, q0, start, kind)
    trajectory = scenario.build_trajectory(robot)
    times = np.arange(round(scenario.duration / scenario.period) + 1) * scenario.period
    check_reachable(robot, trajectory.sample(times).position, times)
    placed = scenario.trajectory.get("plane") == "auto"
    path = check_path(robot, q0, trajectory, scenario.duration)
    _check_path(robot, path, placed)
    asked = resolve_engine_integrator(scenario.plant, scenario.integrator)  # MuJoCo's auto
    integrator = resolve_integrator(robot, q0, scenario.period, scenario.substeps, asked)
    cartesian = CartesianTask(robot, trajectory)
    task, tuning = _task_and_tuning(scenario, robot, q0, cartesian, kind)
    gains = scenario.gains if tuning is None else replace(tuning.gains, **scenario.gain_overrides)
    spec = scenario.strategy  # the h rows' gains, where the scenario gives them
    gains = replace(gains, **{f"h_{key}": spec[key] for key in ("kv", "lam") if key in spec})
    if not scenario.adaptation:
        gains = gains.with_gamma(0.0)
    controller = NeuralAdaptiveController(gains, scenario.network_shape(), scenario.backend)
    prepared = PreparedRun(
        scenario, robot, q0, start, trajectory, path, task, controller, integrator, tuning
    )
    prepared.plant().check_integrator(q0)
    prepared.loop().reset(q0, dynamics=robot.ground_truth)  # the task, the controller, the gains
    prepared.notes = _notes(prepared)
    return prepared


def _task_and_tuning(scenario, robot, q0, cartesian, kind):
    """The task of the strategy and, with derived gains, the tuning (the h rows need both)."""
    augmented = None
    if kind == "augmented":
        criterion = scenario.criterion(robot, q0)
        augmented = AugmentedTask(cartesian, criterion)  # unit scale, for J_h
        augmented.reset(q0)
    if scenario.gain_mode != "auto":
        return (cartesian if augmented is None else augmented), None
    desired = cartesian.desired(
        np.arange(round(scenario.duration / scenario.period) + 1) * scenario.period
    )
    tuning = tune(robot, q0, desired, scenario.period, scenario.network_shape(), augmented)
    if augmented is None:
        return cartesian, tuning
    return AugmentedTask(cartesian, augmented.criterion, scale=tuning.h_scale), tuning


def _notes(prepared: PreparedRun) -> list[str]:
    robot, scenario = prepared.robot, prepared.scenario
    kind, why = scenario.strategy_choice(robot)
    notes = [f"strategy {1 if kind == 'cartesian' else 2} ({kind}): {why}"]
    if scenario.plant.engine != "pinocchio":  # the plant, its integrator and what it was given
        notes.append(f"plant: {scenario.plant.to_dict()}, integrator {prepared.integrator}")
    if robot.auto_locked:
        names = ", ".join(robot.auto_locked)
        notes.append(
            f"locked {len(robot.auto_locked)} joint(s) off the chain to {robot.tool_frame!r} at "
            f"their neutral values: {names}"
        )
    chosen = scenario.path_start(robot)
    if scenario.q0 is None and robot.name != "planar3r":
        start = prepared.start
        origin = (
            ""
            if chosen is None
            else f" (chosen for the path: candidate {chosen.index + 1} of {chosen.tried} tried)"
        )
        notes.append(
            f"start posture{origin} {np.round(prepared.q0, 3).tolist()} rad: σ_min(J) = "
            f"{start.sigma_min:.3g} m/rad, heaviest gravity load {100 * start.gravity_share.max():.0f} % "
            f"of an effort limit (joint {robot.joint_names[start.heaviest_joint()]!r})"
        )
    if prepared.tuning is not None:
        gains, report = prepared.controller.gains, prepared.tuning.report
        rows = gains.row_factors(prepared.task.dimension)
        text = (
            f"gains auto: ω = {report['bandwidth_rad_s']:.3g} rad/s, ζ = {report['damping_ratio']:g} → "
            f"K_v = {per_row(gains.kv, robot.position_rows, robot.m, KV_UNITS)}, Λ = {_rounded(gains.lam)} 1/s, Γ_H = "
            f"{_span(gains.gamma_h_output * rows)}, Γ_C = {_span(gains.gamma_c_output * rows)}, "
            f"Γ_M = {_span(gains.gamma_m_output * rows)} (per row), Γ_hidden = "
            f"{gains.gamma_h_hidden:.3g}, K_θ = {gains.k_theta:.3g}, κ = "
            f"{_span(gains.kappa_rows(prepared.task.dimension))}"
        )
        if isinstance(prepared.task, AugmentedTask):
            text += (
                f"; h rows K_v = {_rounded(gains.h_kv)}, Λ = {_rounded(gains.h_lam)}, scale "
                f"{prepared.task.scale:.3g}"
            )
        notes.append(text + f"; λ·dt = {report['loop_rate_dt']:.2g}")
    if isinstance(prepared.task, AugmentedTask):
        notes += criterion_notes(prepared.task.criterion)
        if not prepared.task.criterion.exact_hessian:
            notes.append(_finite_difference_note(prepared.task))
    return notes


def _finite_difference_note(task: AugmentedTask) -> str:
    """What a criterion without a Hessian of its own costs each step, in gradient calls."""
    criterion = task.criterion
    name = type(getattr(criterion, "base", criterion)).__name__  # the guard's base: the user's
    r = task.redundancy
    return (
        f"criterion {name} has no hessian(q) of its own: J_h differentiates its gradient along "
        f"the {r} null-space direction{'s' if r > 1 else ''}, {2 * r} gradient calls a step "
        "besides the one h needs (a hessian(q) method removes them)"
    )


def _span(values: np.ndarray) -> str:
    low, high = float(np.min(values)), float(np.max(values))
    return f"{low:.3g}" if np.isclose(low, high) else f"{low:.3g}–{high:.3g}"


def _rounded(value) -> str:
    values = np.atleast_1d(np.asarray(value, dtype=float))
    text = ", ".join(f"{v:.3g}" for v in values)
    return text if values.size == 1 else f"({text})"


__all__ = ["GRAVITY_LIMIT", "PreparedRun", "check_gravity", "prepare", "resolve_integrator"]
