"""Desired task-space trajectories (one class per file): the paper's circle and a minimum-jerk line.

A new trajectory subclasses :class:`Trajectory` and implements ``sample(times)``.
"""

from nnac.trajectories.base import DesiredSamples, Trajectory
from nnac.trajectories.circle import Circle
from nnac.trajectories.line import MinimumJerkLine

__all__ = ["Circle", "DesiredSamples", "MinimumJerkLine", "Trajectory"]
