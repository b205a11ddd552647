"""Desired task-space trajectories (one class per file): the paper's circle, a minimum-jerk line,
a Lissajous figure (persistently exciting) and a transition from a moving state to a setpoint.

A new trajectory subclasses :class:`Trajectory` and implements ``sample(times)``.
"""

from nnac.trajectories.base import DesiredSamples, Trajectory
from nnac.trajectories.circle import Circle
from nnac.trajectories.line import MinimumJerkLine
from nnac.trajectories.lissajous import Lissajous
from nnac.trajectories.transition import Transition

__all__ = ["Circle", "DesiredSamples", "Lissajous", "MinimumJerkLine", "Trajectory", "Transition"]
