"""The desired-trajectory interface: x_d(t), ẋ_d(t), ẍ_d(t) in task coordinates."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np

from nnac.checks import positive, real_floats, real_vector, shown
from nnac.exceptions import ConfigurationError, ShapeError, TrajectoryError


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
    """``value`` as a finite float vector of real numbers (:func:`nnac.checks.real_vector`), with a
    clear error for a wrong length, a NaN, text, a bool or a complex number."""
    return real_vector(value, name, dimension)


def horizon_steps(horizon, period: float, rows: int, budget: float, whose: str) -> int:
    """The control steps ``horizon`` [s] spans at ``period`` [s], once its samples (x_d, ẋ_d, ẍ_d:
    3 · 8 bytes per row per step, and one more step) are known to fit ``budget`` [bytes].

    Raises:
        ConfigurationError: a horizon that is not a number > 0, or one over the budget (``whose``
            says which budget it is, and how to raise it), before anything is allocated.
    """
    seconds = positive(horizon, "horizon", "s")
    steps = seconds / period
    needed = 3 * 8 * rows * (steps + 1)
    if not needed <= budget:
        raise ConfigurationError(
            "horizon", f"{seconds:g} s at a period of {period:g} s is {steps:.3g} steps, whose "
            f"desired motion ({rows} rows of x_d, ẋ_d and ẍ_d) would need "
            f"{needed / 2**30:.3g} GiB, over the budget of {budget / 2**30:.3g} GiB ({whose}): "
            "give a shorter horizon",
        )  # fmt: skip
    return round(steps)


def checked_samples(samples, times: np.ndarray, dimension: int) -> DesiredSamples:
    """A trajectory's ``sample(times)`` as three C-contiguous float64 arrays of shape
    (len(times), dimension), all finite.

    Raises:
        ConfigurationError: naming ``trajectory``: not three arrays, not real numbers (text,
            bools, complex numbers), or another shape. TrajectoryError: the first sample that is
            not finite, with its time.
    """
    if not (isinstance(samples, tuple) and len(samples) == 3):
        raise ConfigurationError(
            "trajectory", "sample(times) must give DesiredSamples(position, velocity, "
            f"acceleration), got {shown(samples)}",
        )  # fmt: skip
    shape, checked = (len(times), dimension), []
    for what, array in zip(("position", "velocity", "acceleration"), samples):
        array = real_floats(array, f"trajectory {what}")
        if array.shape != shape:
            raise ShapeError(f"trajectory {what}", shape, array.shape)
        bad = np.flatnonzero(~np.isfinite(array).all(axis=1))
        if bad.size:
            raise TrajectoryError(
                f"the desired {what} is not finite at t = {times[bad[0]]:.4g} s: "
                f"{array[bad[0]].tolist()}"
            )
        checked.append(array)
    return DesiredSamples(*checked)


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
