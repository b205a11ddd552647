"""Scenarios: everything one run needs, from defaults, command-line options or a TOML file.

The default scenario is the paper's section 4 set-up and is kept exactly, so that runs compare:
planar3r, q0 = (0.3, 0.9, 0.9) rad, q̇0 = 0; a circle in the x–z plane of radius 0.2 m and period 5 s
that starts at the tool's initial position, centre 0.2 m in −x from it, counter-clockwise; 20 s at a
1 ms control period; the paper's gains; seed 0. Every other arm runs with nothing tuned by hand: a
start posture, a path and gains derived from its URDF (:mod:`nnac.model.posture`, :mod:`nnac.setup.placement`,
:mod:`nnac.setup.tuning`), unless the scenario says otherwise.

A scenario file has up to six tables, every key optional (the defaults fill the rest), and any
number of ``[[obstacles]]`` (:mod:`nnac.model.obstacles`)::

    [robot]
    name = "planar3r"          # or: urdf = "path/to/arm.urdf"
    tool = "tool"              # tool frame
    axes = "xz"                # task axes
    task = "position"          # or "pose": the tool's position (axes "xyz") and orientation;
                               # "pose5": position and approach axis (turn about it free)
    lock = { }                 # joints to lock: { joint_name = value }; joints off the
                               # base→tool chain are locked at their neutral value anyway
    q0 = [0.3, 0.9, 0.9]       # [rad]; default: the catalog's, or chosen from the URDF

    [trajectory]
    kind = "circle"            # or "line"
    radius = 0.2               # [m]; "auto": a tenth of the reach, at most 0.1 m
    period = 5.0               # [s]
    plane = "auto"             # choose the circle's plane among the task axes' planes
    centre = [0.27, 0.78]      # [m]; omit to start the circle at the tool (centre = start − r·u)
    u = [1, 0]                 # plane of the circle (orthonormal u, v); default the first two axes
    v = [0, 1]
    clockwise = false
    # for a pose task the orientation stays the tool's at the start, or turns from it to
    #   orientation_goal = [rx, ry, rz] (a rotation vector, world axes [rad]) along a
    #   minimum-jerk slerp: orientation_duration = 2.0 [s], orientation_delay = 0.0 [s]
    # for kind = "line": goal = [...] or offset = [...] (goal = start + offset; default a tenth
    #                     of the reach, at most 0.1 m, toward −(first task axis)),
    #                     start = [...] (default: the tool), duration = 2.0, delay = 0.0

    [simulation]
    duration = 20.0            # [s]
    period = 0.001             # control period [s]
    integrator = "auto"        # "rk4", "euler", "implicit" (MuJoCo: "implicitfast" too); auto: rk4
                               # unless the URDF's friction is too stiff, then implicit (MuJoCo: implicitfast)
    substeps = 1
    joint_stops = true         # the plant stops the joints at the URDF's position limits
    max_log_gb = 4.0           # a run whose log would need more memory is refused

    [plant]                    # engine = "pinocchio" or "mujoco", and nnac.sim.plant_options' keys
    [disturbance]              # what the plant does that the controller is not told about
    payload_kg = 0.0           # a point mass on the tool frame [kg] …
    payload_time = 0.0         # … attached at this time [s]
    velocity_noise = 0.0       # white noise on the measured q̇, standard deviation [rad/s]

    [strategy]
    kind = "auto"              # strategy 2 where the arm is redundant for its task (n > m), else
                               # strategy 1; "cartesian" is strategy 1 (τ = Jᵀu), "augmented"
                               # strategy 2 (h = Nᵀ∇Ω driven to 0). The paper's scenario (no robot
                               # named, or planar3r) names "cartesian", as its section 4 runs
    criterion = "joint_displacement"   # or "rest_posture", "joint_limits", "manipulability"
                               # (−log w + posture_weight × rest_posture), "clearance" (from the
                               # [[obstacles]]), "self_collision", a sum "a+b" or a list
                               # ["a", { name = "b", weight = 2.0 }]; your own class:
                               # "package.module:Class" or "path/to/file.py:Class" (a file is
                               # executed as Python; relative to this file's folder), or a table
                               # of parameters: { name = "file.py:Class", target = 1.2 }
    rest = [0.0, 0.0, 0.0]     # rest_posture: q_rest [rad] (default: the start posture)
    weights = 1.0              # rest_posture: diagonal of W (default with auto gains:
                               # √(M_jj/max M_kk) at the start, else 1)
    limit_guard = 0.0          # Ω rises in this share of each joint's range at its limits
                               # (0: no guard; default with auto gains: 0.1)
    kv = 10.0                  # K_v of the h rows, one or one per h row (paper: 10; auto
                               # gains derive it): the controller's h_kv
    lam = 5.0                  # Λ of the h rows (paper: 5; auto gains derive it): h_lam

    [controller]
    gains = "paper"            # or "auto": derived from the URDF (nnac.setup.tuning); the default
                               # for every arm but planar3r. Keys below override either.
    kv = 20.0                  # or one per task row: [20, 20]
    lam = 10.0
    kappa = 0.01
    k_theta = 0.1
    theta_max = 10.0
    gamma = 5.0                # every Γ; or gamma_m_hidden, gamma_m_output, ... one by one
    adaptation = true          # false: Γ = 0, the networks stay at zero output
    regressor_sign = "derived"     # or "paper": the sign in eq. 11's σ ∓ σ'⊙a
    hidden = 5                 # or hidden_m, hidden_c, hidden_h
    seed = 0
    input_bias = "auto"        # true: a constant 1 ends each network input (thresholds); auto:
                               # on with auto gains, off with the paper's (its networks have none)
    backend = "compiled"       # or "numpy"
    h_torque_share = true      # the h rows' τ yields to the tool's at the limits (paper: false)

    [[obstacles]]              # one table per obstacle, fixed, world axes [m]; none by default
    shape = "sphere"           # or "box": size = [sx, sy, sz] (full edges); or "capsule": radius,
    center = [0.4, 0.0, 0.5]   # length (of its segment) and axis = [0, 0, 1] (the default)
    radius = 0.05
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace

import numpy as np

from nnac.checks import check_keys, shown
from nnac.control.controllers import NetworkShape, NeuralAdaptiveController, NeuralGains
from nnac.exceptions import ConfigurationError, TrajectoryError
from nnac.model.obstacles import Obstacle
from nnac.model.robot import Robot
from nnac.model.robot_cache import load_robot
from nnac.setup.criterion_choice import AUTO, criterion_for, described
from nnac.setup.path_start import PathStart, cached_start_for_path, choose_start_for_path
from nnac.setup.placement import LIMIT_CLEARANCE, check_path
from nnac.setup.preparation import prepare
from nnac.setup.scenario_path import build_trajectory, path_given
from nnac.sim.plant_options import PlantOptions
from nnac.tasks.cartesian import Task
from nnac.tasks.criteria import RedundancyCriterion
from nnac.trajectories import Trajectory

STRATEGIES = ("cartesian", "augmented")
#: The strategy kinds a scenario may name: a strategy, or ``"auto"`` (:meth:`Scenario.strategy_choice`).
STRATEGY_KINDS = (AUTO, *STRATEGIES)
GAIN_MODES = ("paper", "auto")
#: The task's name → the robot's orientation rows: none, all three, or the approach axis's two.
TASKS = {"position": "none", "pose": "full", "pose5": "axis"}
STRATEGY_KEYS = {"kind", "criterion", "rest", "weights", "limit_guard", "kv", "lam"}


def _load_robot(
    name: str, tool: str | None, axes: str | None, locked: tuple | None, task: str
) -> Robot:
    """The arm for a task kind, loaded once per process (:mod:`nnac.model.robot_cache`: so that its
    start posture is chosen once, and its load's warnings come with every use)."""
    if task not in TASKS:
        raise ConfigurationError("task", f"unknown {shown(task)}; valid: {', '.join(TASKS)}")
    return load_robot(name, tool, axes, locked, TASKS[task])


@dataclass(frozen=True)
class Scenario:
    """One run, fully specified. :meth:`prepare` builds it; :meth:`run` simulates it.

    Attributes:
        robot_name: Catalog name or URDF path of the arm.
        tool_frame, axes, locked_joints: Overrides of the catalog's choices (None: keep them).
        task_kind: ``"position"`` (the tool's position along the axes), ``"pose"`` (position and
            orientation, 6 rows) or ``"pose5"`` (position and approach axis, 5 rows).
        q0: Initial joint positions [rad], (n,); None: the robot's start posture (for planar3r the
            paper's (0.3, 0.9, 0.9), for a URDF one chosen from it).
        trajectory: The ``[trajectory]`` table (see the module docstring).
        duration: Simulated time [s].  period: control period [s].
        integrator, substeps: How the plant is integrated (``"auto"``: see the module docstring).
        joint_stops: Inelastic stops at the URDF's position limits (counted in the log); False: none.
        plant: The engine and the plant's mismatch (:class:`~nnac.sim.plant_options.PlantOptions`).
        max_log_gb: The most memory the run's log may take [GiB]; a longer run is refused.
        payload_kg, payload_time: A point mass [kg] on the tool frame from ``payload_time`` [s]
            on, in the plant only (the controller is not told).
        velocity_noise: White noise on the measured q̇ [rad/s] (standard deviation; seed 0).
        strategy: The ``[strategy]`` table: ``kind`` (``"auto"``, the default: strategy 2 where
            the arm is redundant for its task, else 1; ``"cartesian"``; ``"augmented"``), the
            criterion and the h rows' gains. :func:`default_scenario`, the paper's, names
            ``"cartesian"``.
        gain_mode: ``"paper"`` (:attr:`gains` as they are) or ``"auto"`` (derived by
            :func:`nnac.setup.tuning.tune`, with :attr:`gain_overrides` on top).
        gains: The paper-mode gains (the paper's, with the scenario's overrides).
        gain_overrides: The gains the scenario sets explicitly (they win over derived ones).
        shape: Network sizes and seed (its ``input_bias`` is set by :attr:`input_bias`).
        input_bias: ``True``, ``False`` or ``"auto"`` (the default): whether a constant 1 ends
            each network input; auto turns it on exactly where the gains are derived
            (:meth:`network_shape`).
        adaptation: False sets every Γ to 0 (weights frozen).  backend: ``"compiled"``/``"numpy"``.
        obstacles: Fixed obstacles (:class:`~nnac.model.obstacles.Obstacle`): ``clearance``, viewer.
    """

    robot_name: str = "planar3r"
    tool_frame: str | None = None
    axes: str | None = None
    task_kind: str = "position"
    locked_joints: dict[str, float] | None = None
    q0: np.ndarray | None = None
    trajectory: dict = field(
        default_factory=lambda: {"kind": "circle", "radius": 0.2, "period": 5.0}
    )
    duration: float = 20.0
    period: float = 1e-3
    integrator: str = AUTO
    substeps: int = 1
    joint_stops: bool = True
    max_log_gb: float = 4.0
    payload_kg: float = 0.0
    payload_time: float = 0.0
    velocity_noise: float = 0.0
    strategy: dict = field(default_factory=lambda: {"kind": AUTO})
    gain_mode: str = "paper"
    gains: NeuralGains = field(default_factory=NeuralGains)
    gain_overrides: dict = field(default_factory=dict)
    shape: NetworkShape = field(default_factory=NetworkShape)
    input_bias: bool | str = AUTO
    adaptation: bool = True
    backend: str = "compiled"
    obstacles: tuple[Obstacle, ...] = ()
    plant: PlantOptions = field(default_factory=PlantOptions)

    # ------------------------------------------------------------------ the pieces

    def robot(self) -> Robot:
        """The arm, loaded from the catalog or the URDF file (once per distinct load)."""
        locked = None if self.locked_joints is None else tuple(sorted(self.locked_joints.items()))
        return _load_robot(self.robot_name, self.tool_frame, self.axes, locked, self.task_kind)

    def initial_configuration(self, robot: Robot) -> np.ndarray:
        """q0 for ``robot`` [rad], shape (n,): the scenario's (inside the limits); else the arm's
        start posture, or one chosen for the path where the scenario asks for a path of its own
        (a radius, a plane, a line) or the default path does not keep clear of the limits around
        the arm's start (:meth:`path_start`).

        Raises:
            ConfigurationError: a q0 of the wrong size, non-finite, or outside the URDF limits.
            TrajectoryError: where no start posture tried carries the path asked.
        """
        if self.q0 is not None:
            return robot.check_within_limits(self.q0, "q0")
        chosen = self.path_start(robot)
        return robot.start_posture if chosen is None else chosen.q.copy()

    def path_start(self, robot: Robot) -> PathStart | None:
        """The start posture chosen for this scenario's path (:mod:`nnac.setup.path_start`), or None where
        the arm's own start serves: a q0 or a catalog start given, or the default path placed
        around the arm's start clear of the limits (:data:`nnac.setup.placement.LIMIT_CLEARANCE`).
        Chosen once per arm and path.

        Raises:
            TrajectoryError: where no start posture tried carries the path asked.
        """
        if self.q0 is not None or robot.start_given:
            return None
        key = json.dumps([self.trajectory, self.duration], sort_keys=True, default=str)
        return cached_start_for_path(robot, key, lambda: self._search_path_start(robot))

    def _search_path_start(self, robot: Robot) -> PathStart | None:
        if not path_given(self.trajectory):
            try:  # the default path: placed around the arm's own start where it fits there
                own = robot.start_posture
                check = check_path(robot, own, self.build_trajectory(robot, own), self.duration)
                if check.limit_margin >= LIMIT_CLEARANCE:
                    return None
            except TrajectoryError:
                pass
        return choose_start_for_path(
            robot, lambda q: self.build_trajectory(robot, q), self.duration
        )

    def build_trajectory(self, robot: Robot, q0: np.ndarray | None = None) -> Trajectory:
        """The desired trajectory for ``robot`` starting from q0 [rad], (n,) (default: this
        scenario's start), placed by :mod:`nnac.setup.placement` where its radius or plane is
        ``"auto"``; for a pose task, with its orientation profile. At the scenario's own start
        chosen for the path, the path that choice checked."""
        if q0 is None:
            chosen = self.path_start(robot)
            if chosen is not None:
                return chosen.trajectory
            q0 = self.initial_configuration(robot)
        return build_trajectory(self.trajectory, robot, np.asarray(q0, dtype=float))

    def criterion(self, robot: Robot, q0: np.ndarray | None = None) -> RedundancyCriterion:
        """The strategy-2 criterion Ω for ``robot`` at the start q0 [rad] (default: this scenario's
        start): see :func:`nnac.setup.criterion_choice.criterion_for`."""
        q0 = self.initial_configuration(robot) if q0 is None else q0
        return criterion_for(self.strategy, self.gain_mode == AUTO, robot, q0, self.obstacles)

    @property
    def strategy_kind(self) -> str:
        """The strategy this scenario runs, ``"cartesian"`` or ``"augmented"`` (``"auto"``
        resolved on the scenario's arm: :meth:`strategy_choice`).

        Raises:
            ConfigurationError: for an unknown kind or key of ``[strategy]``.
        """
        kind = self._asked_strategy()
        return kind if kind != AUTO else self.strategy_choice(self.robot())[0]

    def _asked_strategy(self) -> str:
        check_keys(self.strategy, STRATEGY_KEYS, "[strategy]")
        kind = self.strategy.get("kind", AUTO)
        if kind not in STRATEGY_KINDS:
            raise ConfigurationError(
                "strategy.kind", f"unknown {shown(kind)}; valid: {', '.join(STRATEGY_KINDS)}"
            )
        return kind

    def strategy_choice(self, robot: Robot) -> tuple[str, str]:
        """The strategy this scenario runs on ``robot`` and why, in one phrase.

        ``"auto"`` is strategy 2 (``"augmented"``) where the arm is redundant for its task (n > m:
        strategy 1 leaves the self-motion to gravity, the paper's remedy is 2), else strategy 1.

        Raises:
            ConfigurationError: for an unknown kind or key of ``[strategy]``.
        """
        kind = self._asked_strategy()
        redundancy = f"n = {robot.n} joints for m = {robot.m} task rows"
        if kind != AUTO:
            return kind, f"as the scenario names it ({redundancy})"
        if robot.n > robot.m:
            return "augmented", f"auto: {redundancy}, the self-motion needs a criterion"
        return "cartesian", f"auto: {redundancy}, no redundancy to resolve"

    def prepare(self, robot: Robot | None = None, *, criterion=None):
        """Build and check everything the run needs, before any simulation: a
        :class:`nnac.setup.preparation.PreparedRun`.

        Args:
            criterion: Ω instead of the scenario's: a :class:`RedundancyCriterion` instance, or
                any ``[strategy] criterion`` entry; guarded and tuned for as a named one is.
        """
        scenario = self
        if criterion is not None:
            scenario = replace(self, strategy={**self.strategy, "criterion": criterion})
        return prepare(scenario, robot or scenario.robot())

    def task(self, robot: Robot | None = None) -> Task:
        """The task of this scenario's strategy: Cartesian (1) or augmented (2)."""
        return self.prepare(robot).task

    def controller(self, robot: Robot | None = None) -> NeuralAdaptiveController:
        """The neural adaptive controller with this scenario's gains (Γ = 0 without adaptation)."""
        return self.prepare(robot).controller

    def network_shape(self) -> NetworkShape:
        """The networks' shape with the input bias decided: ``"auto"`` gives the paper's networks
        (no bias) with the paper's gains, a constant 1 in each input with derived gains (the
        arm's own start may put joints at zero, where the paper's networks output nothing).

        Raises:
            ConfigurationError: an ``input_bias`` that is not true, false or "auto".
        """
        bias = self.input_bias
        if bias == AUTO:
            bias = self.gain_mode == AUTO
        if not isinstance(bias, (bool, np.bool_)):
            raise ConfigurationError(
                "controller.input_bias", f'must be true, false or "auto", got {shown(bias)}'
            )
        return replace(self.shape, input_bias=bool(bias))

    def with_strategy(self, kind: str, **options) -> Scenario:
        """The same scenario under strategy ``kind`` (``"cartesian"`` or ``"augmented"``), with
        ``options`` as ``[strategy]`` entries (``criterion=`` a RedundancyCriterion instance too)."""
        return replace(self, strategy={**self.strategy, **options, "kind": kind})

    def run(self, progress: bool = False, limit_effort: bool = True, observer=None):
        """Prepare and simulate this scenario; returns the :class:`nnac.sim.log.SimulationLog`.

        Args:
            progress: A progress bar on stderr for a long run.  limit_effort: Clip τ to the URDF's
                effort limits.  observer: A :class:`nnac.sim.observer.Observer` (a live viewer).

        Raises:
            SimulationDivergedError, ViewerStoppedError: with the log up to the stop.
        """
        return self.prepare().run(progress, limit_effort, observer)

    def to_dict(self) -> dict:
        """A JSON-serialisable description for the run's metadata."""
        return {
            "robot": self.robot_name,
            "tool_frame": self.tool_frame,
            "axes": self.axes,
            "task": self.task_kind,
            "locked_joints": self.locked_joints,
            "q0": None if self.q0 is None else np.asarray(self.q0, dtype=float).tolist(),
            "trajectory": self.trajectory,
            "strategy": described(self.strategy),
            "duration": self.duration,
            "period": self.period,
            "integrator": self.integrator,
            "substeps": self.substeps,
            "joint_stops": self.joint_stops,
            "max_log_gb": self.max_log_gb,
            "payload_kg": self.payload_kg,
            "payload_time": self.payload_time,
            "velocity_noise": self.velocity_noise,
            "gain_mode": self.gain_mode,
            "gains": self.gains.to_dict(),
            "gain_overrides": self.gain_overrides,
            "shape": self.shape.to_dict(),
            "input_bias": self.input_bias,
            "adaptation": self.adaptation,
            "backend": self.backend,
            **({"obstacles": [o.to_dict() for o in self.obstacles]} if self.obstacles else {}),
            **({"plant": self.plant.to_dict()} if self.plant != PlantOptions() else {}),
        }


def default_scenario() -> Scenario:
    """The paper's section 4 scenario on planar3r (see the module docstring), under the paper's
    strategy 1 as its section 4 runs it first (``nnac run --strategy augmented`` for its section 5)."""
    return Scenario(strategy={"kind": "cartesian"})
