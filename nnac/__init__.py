"""nnac: stable neural-network adaptive Cartesian control of redundant robot arms.

An implementation of Benallegue, Daachi and M'Sirdi, "Stable Neural Network Adaptive Control of
Redundant Robot Manipulators", on any serial URDF arm loaded with Pinocchio.
"""

from nnac.augmented import AugmentedTask
from nnac.controllers import NetworkShape, NeuralAdaptiveController, NeuralGains
from nnac.criteria import JointDisplacement, JointLimits, RedundancyCriterion, RestPosture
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
from nnac.log import SimulationLog
from nnac.loop import ClosedLoop
from nnac.plant import Plant
from nnac.robot import Robot
from nnac.simulation import simulate
from nnac.task_models import CartesianModel, OperationalSpaceModel
from nnac.tasks import CartesianTask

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
    "simulate",
]
