"""nnac: stable neural-network adaptive Cartesian control of redundant robot arms.

An implementation of Benallegue, Daachi and M'Sirdi, "Stable Neural Network Adaptive Control of
Redundant Robot Manipulators", on any serial URDF arm loaded with Pinocchio.
"""

from nnac.criteria import JointDisplacement, JointLimits, RedundancyCriterion, RestPosture
from nnac.exceptions import (
    ConfigurationError,
    FrameNotFoundError,
    JointNotFoundError,
    NnacError,
    ShapeError,
    SimulationDivergedError,
    TaskAxesError,
    TrajectoryError,
    UnknownRobotError,
    UrdfError,
)
from nnac.robot import Robot
from nnac.task_models import CartesianModel, OperationalSpaceModel

__version__ = "0.1.0"

__all__ = [
    "CartesianModel",
    "ConfigurationError",
    "FrameNotFoundError",
    "JointDisplacement",
    "JointLimits",
    "JointNotFoundError",
    "NnacError",
    "OperationalSpaceModel",
    "RedundancyCriterion",
    "RestPosture",
    "Robot",
    "ShapeError",
    "SimulationDivergedError",
    "TaskAxesError",
    "TrajectoryError",
    "UnknownRobotError",
    "UrdfError",
]
