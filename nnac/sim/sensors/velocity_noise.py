"""White noise on the measured joint velocities: a tachometer or a differentiated encoder."""

from __future__ import annotations

import numpy as np

from nnac.checks import non_negative
from nnac.sim.sensors.base import Sensor

#: Control steps of noise drawn at a time. NumPy's generator lets go of the GIL on every call,
#: which costs a step a wait on any thread that wants it (:mod:`nnac.model.row_selection`); drawn in
#: blocks, the noise is the same, value for value, as one draw per step.
BLOCK_STEPS = 1024


class VelocityNoise(Sensor):
    """q measured exactly, q̇ with white Gaussian noise of standard deviation ``std`` [rad/s].

    Args:
        std: The noise's standard deviation [rad/s], ≥ 0.
        seed: Seed of the noise; the same seed gives the same noise run after run.
    """

    def __init__(self, std: float, seed: int = 0):
        self.std = non_negative(std, "velocity_noise", "rad/s")
        self.seed = int(seed)
        self.reset(0)

    def reset(self, n: int) -> None:
        """Restart the noise from its seed."""
        self._rng = np.random.default_rng(self.seed)
        self._block = np.empty((0, n))
        self._next = 0

    def read(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(q, q̇ + noise)."""
        if self.std == 0.0:
            return q, qd
        if self._next == len(self._block) or self._block.shape[1] != qd.shape[0]:
            self._block = self._rng.normal(0.0, self.std, (BLOCK_STEPS, qd.shape[0]))
            self._next = 0
        self._next += 1
        return q, qd + self._block[self._next - 1]

    def to_dict(self) -> dict:
        return {"kind": "velocity_noise", "std_rad_s": self.std, "seed": self.seed}
