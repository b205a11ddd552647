"""Scenarios: everything one run needs, from defaults, command-line options or a TOML file.

The default scenario is the paper's section 4 set-up and is kept exactly, so that runs compare:
planar3r, q0 = (0.3, 0.9, 0.9) rad, q̇0 = 0; a circle in the x–z plane of radius 0.2 m and period 5 s
that starts at the tool's initial position, centre 0.2 m in −x from it, counter-clockwise; 20 s at a
1 ms control period; the paper's gains; seed 0.

A scenario file has up to four tables, every key optional (the defaults above fill the rest)::

    [robot]
    name = "planar3r"          # or: urdf = "path/to/arm.urdf"
    tool = "tool"              # tool frame
    axes = "xz"                # task axes
    lock = { }                 # joints to lock: { joint_name = value }
    q0 = [0.3, 0.9, 0.9]       # [rad]

    [trajectory]
    kind = "circle"            # or "line"
    radius = 0.2               # [m]
    period = 5.0               # [s]
    centre = [0.27, 0.78]      # [m]; omit to start the circle at the tool (centre = start − r·u)
    u = [1, 0]                 # plane of the circle (orthonormal u, v); default the first two axes
    v = [0, 1]
    clockwise = false
    # for kind = "line": goal = [...] or offset = [...] (goal = start + offset; default
    #                     0.1 m toward −(first task axis)), start = [...] (default: the tool),
    #                     duration = 2.0, delay = 0.0

    [simulation]
    duration = 20.0            # [s]
    period = 0.001             # control period [s]
    integrator = "rk4"         # or "euler"
    substeps = 1

    [strategy]
    kind = "cartesian"         # strategy 1; "augmented" is strategy 2 (h = Nᵀ∇Ω driven to 0)
    criterion = "joint_displacement"   # or "rest_posture", "joint_limits"
    rest = [0.0, 0.0, 0.0]     # rest_posture: q_rest [rad] (default: the start posture)
    weights = 1.0              # rest_posture: diagonal of W
    kv = 10.0                  # K_v of the h rows (paper: 10)
    lam = 5.0                  # Λ of the h rows (paper: 5)

    [controller]
    kv = 20.0                  # or one per task row: [20, 20]
    lam = 10.0
    kappa = 0.01
    k_theta = 0.1
    theta_max = 10.0
    gamma = 5.0                # every Γ; or gamma_m_hidden, gamma_m_output, ... one by one
    adaptation = true          # false: Γ = 0, the networks stay at zero output
    first_layer_sign = "derived"   # or "paper"
    hidden = 5                 # or hidden_m, hidden_c, hidden_h
    seed = 0
    backend = "compiled"       # or "numpy"
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

import numpy as np

from nnac.augmented import AugmentedTask
from nnac.controllers import NetworkShape, NeuralAdaptiveController, NeuralGains
from nnac.criteria import JointDisplacement, JointLimits, RedundancyCriterion, RestPosture
from nnac.exceptions import ConfigurationError
from nnac.robot import Robot
from nnac.simulation import Plant, SimulationLog, simulate
from nnac.tasks import CartesianTask, Task
from nnac.trajectories import Circle, MinimumJerkLine, Trajectory

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

TRAJECTORY_KINDS = ("circle", "line")
STRATEGIES = ("cartesian", "augmented")
CRITERIA = ("joint_displacement", "rest_posture", "joint_limits")


@dataclass(frozen=True)
class Scenario:
    """One run, fully specified. Build the pieces with :meth:`robot`, :meth:`task`, :meth:`controller`.

    Attributes:
        robot_name: Catalog name or URDF path of the arm.
        tool_frame, axes, locked_joints: Overrides of the catalog's choices (None: keep them).
        q0: Initial joint positions [rad], (n,); None: the robot's start posture (for planar3r the
            paper's (0.3, 0.9, 0.9)).
        trajectory: The ``[trajectory]`` table (see the module docstring).
        duration: Simulated time [s].  period: control period [s].
        integrator, substeps: How the plant is integrated.
        strategy: The ``[strategy]`` table: ``kind`` (``"cartesian"`` or ``"augmented"``), the
            criterion and the h rows' gains.
        gains: Controller gains.  shape: Network sizes and seed.
        adaptation: False sets every Γ to 0 (weights frozen, networks at zero output).
        backend: ``"compiled"`` or ``"numpy"``.
    """

    robot_name: str = "planar3r"
    tool_frame: str | None = None
    axes: str | None = None
    locked_joints: dict[str, float] | None = None
    q0: np.ndarray | None = None
    trajectory: dict = field(
        default_factory=lambda: {"kind": "circle", "radius": 0.2, "period": 5.0}
    )
    duration: float = 20.0
    period: float = 1e-3
    integrator: str = "rk4"
    substeps: int = 1
    strategy: dict = field(default_factory=lambda: {"kind": "cartesian"})
    gains: NeuralGains = field(default_factory=NeuralGains)
    shape: NetworkShape = field(default_factory=NetworkShape)
    adaptation: bool = True
    backend: str = "compiled"

    def robot(self) -> Robot:
        """The arm, loaded from the catalog or the URDF file."""
        return Robot.load(self.robot_name, self.tool_frame, self.axes, self.locked_joints)

    def initial_configuration(self, robot: Robot) -> np.ndarray:
        """q0 for ``robot`` [rad], shape (n,): the scenario's, or the robot's start posture."""
        if self.q0 is None:
            return robot.start_posture.copy()
        return robot.check_configuration(self.q0, "q0")

    def build_trajectory(self, robot: Robot) -> Trajectory:
        """The desired trajectory for ``robot`` starting from q0."""
        spec = dict(self.trajectory)
        kind = spec.pop("kind", "circle")
        start = robot.position(self.initial_configuration(robot))
        allowed = {
            "circle": {"radius", "period", "centre", "u", "v", "clockwise"},
            "line": {"goal", "offset", "start", "duration", "delay"},
        }
        if kind not in allowed:
            raise ConfigurationError(
                "trajectory.kind", f"unknown {kind!r}; valid: {', '.join(TRAJECTORY_KINDS)}"
            )
        _check_keys(spec, allowed[kind], f"[trajectory] ({kind})")
        if kind == "circle":
            args = dict(
                radius=spec.get("radius", 0.2),
                period=spec.get("period", 5.0),
                u=spec.get("u"),
                v=spec.get("v"),
                clockwise=spec.get("clockwise", False),
            )
            if "centre" in spec:
                return Circle(spec["centre"], **args)
            return Circle.starting_at(start, **args)
        line_start = np.asarray(spec.get("start", start), dtype=float)
        if "goal" in spec and "offset" in spec:
            raise ConfigurationError("trajectory", "give a line's goal or its offset, not both")
        if "goal" in spec:
            goal = spec["goal"]
        else:  # default: 0.1 m toward −(first task axis), a move every catalog arm can make
            default = -0.1 * np.eye(robot.m)[0]
            goal = line_start + np.asarray(spec.get("offset", default), dtype=float)
        return MinimumJerkLine(line_start, goal, spec.get("duration", 2.0), spec.get("delay", 0.0))

    def criterion(self, robot: Robot) -> RedundancyCriterion:
        """The strategy-2 criterion Ω for ``robot`` (the paper's ½qᵀq by default)."""
        spec = dict(self.strategy)
        kind = spec.get("criterion", "joint_displacement")
        if kind == "joint_displacement":
            return JointDisplacement()
        if kind == "rest_posture":
            rest = spec.get("rest")
            rest = self.initial_configuration(robot) if rest is None else rest
            return RestPosture(rest, spec.get("weights", 1.0))
        if kind == "joint_limits":
            return JointLimits.from_robot(robot)
        raise ConfigurationError(
            "strategy.criterion", f"unknown {kind!r}; valid: {', '.join(CRITERIA)}"
        )

    def task(self, robot: Robot | None = None) -> Task:
        """The task of this scenario's strategy: Cartesian (1) or augmented (2)."""
        robot = robot or self.robot()
        cartesian = CartesianTask(robot, self.build_trajectory(robot))
        kind = self.strategy.get("kind", "cartesian")
        _check_keys(
            self.strategy, {"kind", "criterion", "rest", "weights", "kv", "lam"}, "[strategy]"
        )
        if kind == "cartesian":
            return cartesian
        if kind == "augmented":
            return AugmentedTask(
                cartesian,
                self.criterion(robot),
                kv=self.strategy.get("kv", 10.0),
                lam=self.strategy.get("lam", 5.0),
            )
        raise ConfigurationError(
            "strategy.kind", f"unknown {kind!r}; valid: {', '.join(STRATEGIES)}"
        )

    def with_strategy(self, kind: str, **options) -> Scenario:
        """The same scenario under strategy ``kind`` (``"cartesian"`` or ``"augmented"``)."""
        return replace(self, strategy={**self.strategy, **options, "kind": kind})

    def controller(self) -> NeuralAdaptiveController:
        """The neural adaptive controller with this scenario's gains (Γ = 0 without adaptation)."""
        gains = self.gains if self.adaptation else self.gains.with_gamma(0.0)
        return NeuralAdaptiveController(gains, self.shape, self.backend)

    def run(
        self,
        progress: bool = False,
        saturate: bool = True,
        observer=None,
        observer_errors: str = "continue",
    ) -> SimulationLog:
        """Simulate this scenario and return the log (see :func:`nnac.simulation.simulate`).

        Raises:
            SimulationDivergedError: with the log up to the last finite step.
        """
        robot = self.robot()
        return simulate(
            self.task(robot),
            self.controller(),
            self.initial_configuration(robot),
            duration=self.duration,
            period=self.period,
            plant=Plant(robot, self.integrator, self.substeps, saturate),
            progress=progress,
            metadata={"scenario": self.to_dict()},
            observer=observer,
            observer_errors=observer_errors,
        )

    def to_dict(self) -> dict:
        """A JSON-serialisable description for the run's metadata."""
        return {
            "robot": self.robot_name,
            "tool_frame": self.tool_frame,
            "axes": self.axes,
            "locked_joints": self.locked_joints,
            "q0": None if self.q0 is None else np.asarray(self.q0, dtype=float).tolist(),
            "trajectory": self.trajectory,
            "strategy": self.strategy,
            "duration": self.duration,
            "period": self.period,
            "integrator": self.integrator,
            "substeps": self.substeps,
            "gains": self.gains.to_dict(),
            "shape": self.shape.to_dict(),
            "adaptation": self.adaptation,
            "backend": self.backend,
        }


def default_scenario() -> Scenario:
    """The paper's section 4 scenario on planar3r (see the module docstring)."""
    return Scenario()


#: What suits each catalog arm, as scenario-file tables over the defaults (the paper's, for planar3r).
#: For the three example-robot-data arms, all position tasks (xyz):
#: - a vertical circle (x–z) of radius 0.1 m and period 5 s from the start posture, which the catalog
#:   chooses away from singularities and joint limits;
#: - Γ = 20 (the paper: 5): they carry 30–50 N of Cartesian gravity at the tool against the planar
#:   arm's 13 N, so Ĥ* must learn outputs three or four times larger in the same time; with Γ = 5 the
#:   UR5's strategy-2 error over the last 5 s of 20 s is 13.8 mm, with 20 it is 3.3 mm;
#: - the rest-posture criterion at the start posture for strategy 2, with h rows K_v, Λ chosen so that
#:   the loop's fastest damping rate (:mod:`nnac.stability`) stays well inside 2/dt at 1 ms: the
#:   Panda's light wrist puts K_v = 10 at λ·dt = 2.0, so its h rows use K_v = 2 (λ·dt = 0.77); the
#:   xArm7's last joints (10⁻⁴ kg·m² for joint 7) put unit weights at λ·dt = 94, so its criterion
#:   weighs the wrist joints 0.1, 0.1, 0.01 (λ·dt = 0.71 with K_v = 10).
#: - The xArm7's URDF friction (2 N·m·s/rad on 10⁻⁴ kg·m²) is too stiff for an explicit integrator
#:   at any useful step, so its plant uses ``integrator = "implicit"``.
_VERTICAL_CIRCLE = {
    "kind": "circle",
    "radius": 0.1,
    "period": 5.0,
    "u": [1.0, 0.0, 0.0],
    "v": [0.0, 0.0, 1.0],
}
ROBOT_PRESETS: dict[str, dict] = {
    "planar3r": {},
    "panda": {
        "robot": {"name": "panda"},
        "trajectory": _VERTICAL_CIRCLE,
        "strategy": {"criterion": "rest_posture", "kv": 2.0, "lam": 5.0},
        "controller": {"gamma": 20.0},
    },
    "ur5": {
        "robot": {"name": "ur5"},
        "trajectory": _VERTICAL_CIRCLE,
        "strategy": {"criterion": "rest_posture", "kv": 10.0, "lam": 5.0},
        "controller": {"gamma": 20.0},
    },
    "xarm7": {
        "robot": {"name": "xarm7"},
        "trajectory": _VERTICAL_CIRCLE,
        "strategy": {
            "criterion": "rest_posture",
            "weights": [1.0, 1.0, 1.0, 1.0, 0.1, 0.1, 0.01],
            "kv": 10.0,
            "lam": 5.0,
        },
        "simulation": {"integrator": "implicit"},
        "controller": {"gamma": 20.0},
    },
}


def scenario_for(robot: str) -> Scenario:
    """The default scenario adapted to a catalog arm (:data:`ROBOT_PRESETS`), or to a URDF path."""
    preset = ROBOT_PRESETS.get(robot)
    if preset is None:
        return replace(
            default_scenario(),
            robot_name=robot,
            trajectory={"kind": "circle", "radius": 0.1, "period": 5.0},
        )
    return apply_overrides(default_scenario(), preset)


def _check_keys(table: dict, valid: set[str], where: str) -> None:
    unknown = sorted(set(table) - set(valid))
    if unknown:
        raise ConfigurationError(
            where, f"unknown key {unknown[0]!r}; valid keys: {', '.join(sorted(valid))}"
        )


_GAIN_KEYS = {f.name for f in fields(NeuralGains)}
_SHAPE_KEYS = {f.name for f in fields(NetworkShape)}


def apply_overrides(scenario: Scenario, table: dict[str, dict]) -> Scenario:
    """The scenario with the entries of a scenario-file-shaped dict applied on top.

    Raises:
        ConfigurationError: for an unknown table or key, or an invalid value.
    """
    try:
        return _apply_overrides(scenario, table)
    except (TypeError, ValueError) as error:  # a string where a number goes, and the like
        raise ConfigurationError(
            "scenario", f"an entry has the wrong type or value: {error}"
        ) from None


def _apply_overrides(scenario: Scenario, table: dict[str, dict]) -> Scenario:
    _check_keys(table, {"robot", "trajectory", "strategy", "simulation", "controller"}, "scenario")
    for name, value in table.items():
        if not isinstance(value, dict):
            raise ConfigurationError(f"[{name}]", f"must be a table of keys, got {value!r}")
    changes: dict = {}
    robot = dict(table.get("robot", {}))
    _check_keys(robot, {"name", "urdf", "tool", "axes", "lock", "q0"}, "[robot]")
    if "name" in robot and "urdf" in robot:
        raise ConfigurationError("[robot]", "give either name or urdf, not both")
    if "name" in robot or "urdf" in robot:
        changes["robot_name"] = str(robot.get("name", robot.get("urdf")))
    for key, attribute in (("tool", "tool_frame"), ("axes", "axes"), ("lock", "locked_joints")):
        if key in robot:
            changes[attribute] = robot[key]
    if "q0" in robot:
        changes["q0"] = np.asarray(robot["q0"], dtype=float)
    if "trajectory" in table:
        merged = dict(scenario.trajectory)
        if table["trajectory"].get("kind", merged.get("kind")) != merged.get("kind"):
            merged = {}
        merged.update(table["trajectory"])
        changes["trajectory"] = merged
    if "strategy" in table:
        changes["strategy"] = {**scenario.strategy, **table["strategy"]}
    simulation = table.get("simulation", {})
    _check_keys(simulation, {"duration", "period", "integrator", "substeps"}, "[simulation]")
    changes.update(simulation)
    controller = dict(table.get("controller", {}))
    _check_keys(
        controller,
        _GAIN_KEYS | _SHAPE_KEYS | {"gamma", "hidden", "adaptation", "backend"},
        "[controller]",
    )
    gains = scenario.gains
    if "gamma" in controller:
        gains = gains.with_gamma(controller.pop("gamma"))
    gains = replace(gains, **{k: controller.pop(k) for k in list(controller) if k in _GAIN_KEYS})
    shape_changes = {k: controller.pop(k) for k in list(controller) if k in _SHAPE_KEYS}
    if "hidden" in controller:
        size = controller.pop("hidden")
        shape_changes.update(hidden_m=size, hidden_c=size, hidden_h=size)
    changes.update(gains=gains, shape=replace(scenario.shape, **shape_changes))
    if "adaptation" in controller and not isinstance(controller["adaptation"], bool):
        raise ConfigurationError(
            "controller.adaptation", f"must be true or false, got {controller['adaptation']!r}"
        )
    changes.update(controller)  # adaptation, backend
    return replace(scenario, **changes)


def load_scenario(path: str | Path, base: Scenario | None = None) -> Scenario:
    """Read a TOML scenario file on top of ``base`` (the default scenario).

    A relative ``urdf`` path in the file is taken relative to the file's folder.

    Raises:
        ConfigurationError: a missing file, invalid TOML, or an unknown or invalid entry.
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigurationError("scenario", f"{path}: no such file")
    try:
        table = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as error:
        raise ConfigurationError("scenario", f"{path}: invalid TOML: {error}") from None
    robot = table.get("robot", {})
    if isinstance(robot, dict) and "urdf" in robot and not Path(str(robot["urdf"])).is_absolute():
        robot["urdf"] = str((path.parent / str(robot["urdf"])).resolve())
    if base is None:  # a named arm starts from its preset, as `nnac run --robot NAME` does
        name = robot.get("name") if isinstance(robot, dict) else None
        base = scenario_for(str(name)) if name else default_scenario()
    return validated(apply_overrides(base, table))


def validated(scenario: Scenario) -> Scenario:
    """The scenario, after building its robot, trajectory, task and controller once.

    Raises:
        ConfigurationError: for any entry of the wrong type or value, named as well as Python
            allows (a scenario file's numbers that are strings, say).
    """
    for name in ("duration", "period"):
        value = getattr(scenario, name)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigurationError(
                f"simulation.{name}", f"must be a number of seconds, got {value!r}"
            )
    try:
        robot = scenario.robot()
        scenario.task(robot)
        scenario.controller()
        Plant(robot, scenario.integrator, scenario.substeps)
    except (TypeError, ValueError) as error:
        raise ConfigurationError(
            "scenario", f"an entry has the wrong type or value: {error}"
        ) from None
    return scenario
