"""The sensor interface: what the controller is given of the plant's state at each step."""

from __future__ import annotations

import numpy as np


class Sensor:
    """A perfect sensor: the controller measures the true (q, q̇). Subclasses add what is not ideal.

    The simulation calls :meth:`reset` once per run and :meth:`read` once per control step; the
    plant and the log keep the true state.
    """

    def reset(self, n: int) -> None:
        """Prepare for a run of an arm with n joints (a sensor with state starts it here)."""

    def read(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The measured (q [rad], q̇ [rad/s]), each (n,), given the true ones."""
        return q, qd

    def to_dict(self) -> dict:
        """A JSON-serialisable description for the run's metadata."""
        return {"kind": "perfect"}
