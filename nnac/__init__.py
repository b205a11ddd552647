"""nnac: stable neural-network adaptive Cartesian control of redundant robot arms.

An implementation of Benallegue, Daachi and M'Sirdi, "Stable Neural Network Adaptive Control of
Redundant Robot Manipulators", on any serial URDF arm loaded with Pinocchio.
"""

from nnac.control.controllers import NetworkShape, NeuralAdaptiveController, NeuralGains
from nnac.control.loop import ClosedLoop
from nnac.exceptions import (
    ConfigurationError,
    ControlLoopError,
    EffortLimitError,
    FrameNotFoundError,
    JointLimitError,
    JointNotFoundError,
    NnacError,
    NotResetError,
    PathOutOfReachError,
    PlantMismatchError,
    ShapeError,
    SignalError,
    SimulationDivergedError,
    SingularConfigurationError,
    TaskAxesError,
    TrajectoryError,
    UnknownRobotError,
    UrdfError,
    ViewerStoppedError,
    WeightsMismatchError,
)
from nnac.model.robot import Robot
from nnac.model.task_models import CartesianModel, OperationalSpaceModel
from nnac.setup.presets import scenario_for
from nnac.sim.log import SimulationLog
from nnac.sim.plant import Plant
from nnac.sim.plant_options import PlantOptions
from nnac.sim.plants import make_plant
from nnac.sim.simulation import simulate
from nnac.tasks.augmented import AugmentedTask
from nnac.tasks.cartesian import CartesianTask
from nnac.tasks.criteria import (
    JointDisplacement,
    JointLimits,
    Manipulability,
    RedundancyCriterion,
    RestPosture,
)
from nnac.viewer.notebook import show

__version__ = "0.1.0"

__all__ = [
    "AugmentedTask",
    "CartesianModel",
    "CartesianTask",
    "ClosedLoop",
    "ConfigurationError",
    "ControlLoopError",
    "EffortLimitError",
    "FrameNotFoundError",
    "JointDisplacement",
    "JointLimitError",
    "JointLimits",
    "JointNotFoundError",
    "Manipulability",
    "NetworkShape",
    "NeuralAdaptiveController",
    "NeuralGains",
    "NnacError",
    "NotResetError",
    "OperationalSpaceModel",
    "PathOutOfReachError",
    "Plant",
    "PlantMismatchError",
    "PlantOptions",
    "RedundancyCriterion",
    "RestPosture",
    "Robot",
    "ShapeError",
    "SignalError",
    "SimulationDivergedError",
    "SimulationLog",
    "SingularConfigurationError",
    "TaskAxesError",
    "TrajectoryError",
    "UnknownRobotError",
    "UrdfError",
    "ViewerStoppedError",
    "WeightsMismatchError",
    "make_plant",
    "scenario_for",
    "show",
    "simulate",
]
