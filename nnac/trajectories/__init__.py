"""Desired task-space trajectories (one class per file): the paper's circle, a minimum-jerk line,
and a Lissajous figure (persistently exciting).

A new trajectory subclasses :class:`Trajectory` and implements ``sample(times)``.
"""

from nnac.trajectories.base import DesiredSamples, Trajectory
from nnac.trajectories.circle import Circle
from nnac.trajectories.line import MinimumJerkLine
from nnac.trajectories.lissajous import Lissajous

__all__ = ["Circle", "DesiredSamples", "Lissajous", "MinimumJerkLine", "Trajectory"]
