"""nnac: stable neural-network adaptive Cartesian control of redundant robot arms.

An implementation of Benallegue, Daachi and M'Sirdi, "Stable Neural Network Adaptive Control of
Redundant Robot Manipulators", on any serial URDF arm loaded with Pinocchio.
"""

from nnac.control.controllers import NetworkShape, NeuralAdaptiveController, NeuralGains
from nnac.control.loop import ClosedLoop
from nnac.exceptions import (
    ConfigurationError,
    ControlLoopError,
    FrameNotFoundError,
    JointNotFoundError,
    NnacError,
    ShapeError,
    SignalError,
    SimulationDivergedError,
    TaskAxesError,
    TrajectoryError,
    UnknownRobotError,
    UrdfError,
    ViewerStoppedError,
)
from nnac.model.robot import Robot
from nnac.model.task_models import CartesianModel, OperationalSpaceModel
from nnac.setup.presets import scenario_for
from nnac.sim.log import SimulationLog
from nnac.sim.plant import Plant
from nnac.sim.simulation import simulate
from nnac.tasks.augmented import AugmentedTask
from nnac.tasks.cartesian import CartesianTask
from nnac.tasks.criteria import JointDisplacement, JointLimits, RedundancyCriterion, RestPosture

__version__ = "0.1.0"

__all__ = [
    "AugmentedTask",
    "CartesianModel",
    "CartesianTask",
    "ClosedLoop",
    "ConfigurationError",
    "ControlLoopError",
    "FrameNotFoundError",
    "JointDisplacement",
    "JointLimits",
    "JointNotFoundError",
    "NetworkShape",
    "NeuralAdaptiveController",
    "NeuralGains",
    "NnacError",
    "OperationalSpaceModel",
    "Plant",
    "RedundancyCriterion",
    "RestPosture",
    "Robot",
    "ShapeError",
    "SignalError",
    "SimulationDivergedError",
    "SimulationLog",
    "TaskAxesError",
    "TrajectoryError",
    "UnknownRobotError",
    "UrdfError",
    "ViewerStoppedError",
    "scenario_for",
    "simulate",
]
