"""The desired-trajectory interface: x_d(t), ẋ_d(t), ẍ_d(t) in task coordinates."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np

from nnac.exceptions import ConfigurationError


class DesiredSamples(NamedTuple):
    """A desired trajectory sampled at given times.

    Attributes:
        position: x_d [m], shape (N, m).
        velocity: ẋ_d [m/s], shape (N, m).
        acceleration: ẍ_d [m/s²], shape (N, m).
    """

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


class Trajectory(ABC):
    """A desired task-space trajectory, twice differentiable in time.

    Subclasses implement :meth:`sample` on a vector of times; the simulation samples the whole run at
    once before the loop starts, so a trajectory costs nothing per control step.
    """

    #: Task dimension m of the positions this trajectory gives.
    dimension: int

    @abstractmethod
    def sample(self, times: np.ndarray) -> DesiredSamples:
        """Desired position, velocity and acceleration at ``times`` [s], shape (N,) each → (N, m)."""

    def at(self, time: float) -> DesiredSamples:
        """The trajectory at one time [s]: a :class:`DesiredSamples` of (m,) arrays."""
        samples = self.sample(np.array([float(time)]))
        return DesiredSamples(*(array[0] for array in samples))

    def to_dict(self) -> dict:
        """A JSON-serialisable description (kind and parameters), for logs and summaries."""
        return {"kind": type(self).__name__}


def as_vector(value, name: str, dimension: int | None = None) -> np.ndarray:
    """``value`` as a finite float vector, with a clear error for a wrong length or a NaN."""
    array = np.atleast_1d(np.asarray(value, dtype=float))
    if array.ndim != 1 or (dimension is not None and array.size != dimension):
        expected = f"({dimension},)" if dimension is not None else "a vector"
        raise ConfigurationError(name, f"expected shape {expected}, got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ConfigurationError(name, f"has a non-finite entry: {array}")
    return array
