"""A Lissajous figure: each task axis a sine of its own frequency (a persistently exciting path)."""

from __future__ import annotations

import numpy as np

from nnac.exceptions import ConfigurationError
from nnac.trajectories.base import DesiredSamples, Trajectory, as_vector


class Lissajous(Trajectory):
    """x_d,i(t) = start_i + A_i (sin(ω_i t + φ_i) − sin φ_i): through ``start`` at t = 0.

    With frequencies that are not multiples of one another the motion never repeats, which is what
    parameter identification needs (persistent excitation).

    Args:
        start: The position at t = 0 [m], (m,).
        amplitudes: A_i [m], (m,).  frequencies: ω_i [rad/s], (m,), > 0.
        phases: φ_i [rad], (m,); default 0.
    """

    def __init__(self, start, amplitudes, frequencies, phases=None):
        self.start = as_vector(start, "lissajous start")
        self.dimension = self.start.size
        self.amplitudes = as_vector(amplitudes, "lissajous amplitudes", self.dimension)
        self.frequencies = as_vector(frequencies, "lissajous frequencies", self.dimension)
        if np.any(self.frequencies <= 0):
            raise ConfigurationError(
                "lissajous frequencies", f"must be > 0 rad/s, got {self.frequencies}"
            )
        self.phases = (
            np.zeros(self.dimension)
            if phases is None
            else as_vector(phases, "lissajous phases", self.dimension)
        )

    def sample(self, times: np.ndarray) -> DesiredSamples:
        angle = np.asarray(times, dtype=float)[:, None] * self.frequencies + self.phases
        a, w = self.amplitudes, self.frequencies
        position = self.start + a * (np.sin(angle) - np.sin(self.phases))
        return DesiredSamples(position, a * w * np.cos(angle), -a * w**2 * np.sin(angle))

    def to_dict(self) -> dict:
        return {
            "kind": "lissajous",
            "start": self.start.tolist(),
            "amplitudes": self.amplitudes.tolist(),
            "frequencies": self.frequencies.tolist(),
            "phases": self.phases.tolist(),
        }
