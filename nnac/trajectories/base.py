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
        return sample_once(self.sample, time)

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


def sample_once(sample, time: float) -> DesiredSamples:
    """``sample`` (a ``times → DesiredSamples`` function) at one time [s], as (m,) arrays."""
    samples = sample(np.array([float(time)]))
    return DesiredSamples(*(array[0] for array in samples))


def minimum_jerk(times: np.ndarray, delay: float, duration: float) -> tuple[np.ndarray, ...]:
    """Flash and Hogan's profile s = 10τ³ − 15τ⁴ + 6τ⁵, τ = (t − delay)/T clipped to [0, 1], with
    ṡ [1/s] and s̈ [1/s²]: each (N,), zero rate and acceleration at both ends and outside."""
    tau = np.clip((np.asarray(times, dtype=float) - delay) / duration, 0.0, 1.0)
    moving = (tau > 0.0) & (tau < 1.0)
    profile = tau**3 * (10 - 15 * tau + 6 * tau**2)
    rate = np.where(moving, 30 * tau**2 * (1 - tau) ** 2 / duration, 0.0)
    curvature = np.where(moving, 60 * tau * (1 - tau) * (1 - 2 * tau) / duration**2, 0.0)
    return profile, rate, curvature
