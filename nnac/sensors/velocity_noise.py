"""White noise on the measured joint velocities: a tachometer or a differentiated encoder."""

from __future__ import annotations

import numpy as np

from nnac.checks import non_negative
from nnac.sensors.base import Sensor


class VelocityNoise(Sensor):
    """q measured exactly, q̇ with white Gaussian noise of standard deviation ``std`` [rad/s].

    Args:
        std: The noise's standard deviation [rad/s], ≥ 0.
        seed: Seed of the noise; the same seed gives the same noise run after run.
    """

    def __init__(self, std: float, seed: int = 0):
        self.std = non_negative(std, "velocity_noise", "rad/s")
        self.seed = int(seed)
        self._rng = np.random.default_rng(self.seed)

    def reset(self, n: int) -> None:
        """Restart the noise from its seed."""
        self._rng = np.random.default_rng(self.seed)

    def read(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(q, q̇ + noise)."""
        if self.std == 0.0:
            return q, qd
        return q, qd + self._rng.normal(0.0, self.std, qd.shape)

    def to_dict(self) -> dict:
        return {"kind": "velocity_noise", "std_rad_s": self.std, "seed": self.seed}
