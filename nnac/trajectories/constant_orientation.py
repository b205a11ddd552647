"""A constant desired orientation (a pose task's default: the tool's orientation at the start)."""

from __future__ import annotations

import numpy as np

from nnac.trajectories.base import DesiredSamples, as_vector
from nnac.trajectories.pose import OrientationProfile


class ConstantOrientation(OrientationProfile):
    """R_d(t) = exp₃(r), ω_d = ω̇_d = 0.

    Args:
        rotation: r, the rotation vector of R_d in world axes [rad], shape (3,).
    """

    def __init__(self, rotation):
        self.rotation = as_vector(rotation, "orientation", 3)

    def sample(self, times: np.ndarray) -> DesiredSamples:
        count = np.asarray(times).size
        zeros = np.zeros((count, 3))
        return DesiredSamples(np.tile(self.rotation, (count, 1)), zeros, zeros.copy())

    def to_dict(self) -> dict:
        return {"kind": "constant", "rotation": self.rotation.tolist()}
