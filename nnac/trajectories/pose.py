"""A pose trajectory: a position trajectory and an orientation profile side by side.

A pose task's desired samples have six rows: the position x_d [m] (and its ẋ_d, ẍ_d), then the
orientation as a rotation vector r_d = log₃(R_d) in world axes [rad], whose velocity and
acceleration rows are the angular velocity ω_d [rad/s] and acceleration ω̇_d [rad/s²] in world axes
(not the time derivatives of r_d, which jump where r_d wraps). The task compares orientations on
SO(3) (:func:`nnac.model.orientation.rotation_difference`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from nnac.exceptions import ConfigurationError
from nnac.trajectories.base import DesiredSamples, Trajectory, sample_once


class OrientationProfile(ABC):
    """A desired orientation R_d(t) with its world-axes angular velocity and acceleration."""

    @abstractmethod
    def sample(self, times: np.ndarray) -> DesiredSamples:
        """r_d = log₃(R_d) [rad], ω_d [rad/s] and ω̇_d [rad/s²] at ``times`` [s], each (N, 3)."""

    def at(self, time: float) -> DesiredSamples:
        """The profile at one time [s]: r_d, ω_d, ω̇_d as (3,) arrays."""
        return sample_once(self.sample, time)

    def to_dict(self) -> dict:
        """A JSON-serialisable description."""
        return {"kind": type(self).__name__}


class PoseTrajectory(Trajectory):
    """The tool's position along ``position`` and its orientation along ``orientation``.

    Args:
        position: A trajectory of the tool's position, dimension 3 [m].
        orientation: An :class:`OrientationProfile`.

    Raises:
        ConfigurationError: a position trajectory that is not 3-dimensional.
    """

    def __init__(self, position: Trajectory, orientation: OrientationProfile):
        if position.dimension != 3:
            raise ConfigurationError(
                "pose trajectory", f"needs a 3-D position trajectory, got {position.dimension}-D"
            )
        if not isinstance(orientation, OrientationProfile):
            raise ConfigurationError(
                "pose trajectory", f"needs an OrientationProfile, got {type(orientation).__name__}"
            )
        self.position, self.orientation = position, orientation
        self.dimension = 6

    def sample(self, times: np.ndarray) -> DesiredSamples:
        place, turn = self.position.sample(times), self.orientation.sample(times)
        return DesiredSamples(*(np.hstack([a, b]) for a, b in zip(place, turn, strict=True)))

    def to_dict(self) -> dict:
        return {
            "kind": "pose",
            "position": self.position.to_dict(),
            "orientation": self.orientation.to_dict(),
        }
