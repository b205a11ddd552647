"""Desired task-space trajectories (one class per file): the paper's circle, a minimum-jerk line,
a Lissajous figure (persistently exciting) and a transition from a moving state to a setpoint; for
a pose task, a :class:`PoseTrajectory` pairs one of them with an orientation profile (constant, or a
minimum-jerk slerp).

A new trajectory subclasses :class:`Trajectory` and implements ``sample(times)``.
"""

from nnac.trajectories.base import DesiredSamples, Trajectory
from nnac.trajectories.circle import Circle
from nnac.trajectories.constant_orientation import ConstantOrientation
from nnac.trajectories.line import MinimumJerkLine
from nnac.trajectories.lissajous import Lissajous
from nnac.trajectories.pose import OrientationProfile, PoseTrajectory
from nnac.trajectories.slerp import MinimumJerkSlerp
from nnac.trajectories.transition import Transition

__all__ = [
    "Circle",
    "ConstantOrientation",
    "DesiredSamples",
    "Lissajous",
    "MinimumJerkLine",
    "MinimumJerkSlerp",
    "OrientationProfile",
    "PoseTrajectory",
    "Trajectory",
    "Transition",
]
