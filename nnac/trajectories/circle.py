"""The paper's desired trajectory: a circle run at constant angular speed."""

from __future__ import annotations

import numpy as np

from nnac.checks import positive
from nnac.exceptions import ConfigurationError
from nnac.trajectories.base import DesiredSamples, Trajectory, as_vector


class Circle(Trajectory):
    """x_d(t) = c + r (cos ωt · u + sin ωt · v), ω = 2π / period.

    With the default plane (u, v) = (first task axis, second task axis) and a positive period the circle
    runs counter-clockwise in those axes: for the planar arm's ``xz`` task, x_d = c + r(cos ωt, sin ωt).

    Args:
        centre: c [m], shape (m,).
        radius: r [m], > 0.
        period: Time for one turn [s], > 0.
        u, v: Orthonormal vectors spanning the circle's plane, shape (m,) each. Default: the first two
            task axes.
        clockwise: Run the circle the other way.

    Raises:
        ConfigurationError: non-positive radius or period, a task of fewer than two axes, u and v not
            orthonormal.
    """

    def __init__(
        self,
        centre,
        radius: float,
        period: float,
        u=None,
        v=None,
        clockwise: bool = False,
    ):
        self.centre = as_vector(centre, "circle centre")
        self.dimension = self.centre.size
        if self.dimension < 2:
            raise ConfigurationError("circle", "needs a task of at least two axes")
        self.radius = positive(radius, "circle radius", "m")
        self.period = positive(period, "circle period", "s")
        eye = np.eye(self.dimension)
        self.u = eye[0] if u is None else as_vector(u, "circle u", self.dimension)
        self.v = eye[1] if v is None else as_vector(v, "circle v", self.dimension)
        basis = np.stack([self.u, self.v])
        if not np.allclose(basis @ basis.T, np.eye(2), atol=1e-9):
            raise ConfigurationError("circle plane", "u and v must be orthonormal")
        self.clockwise = bool(clockwise)

    @classmethod
    def starting_at(
        cls,
        start,
        radius: float,
        period: float,
        u=None,
        v=None,
        clockwise: bool = False,
    ) -> Circle:
        """The circle through ``start`` at t = 0, with its centre at start − r·u.

        This is the paper's set-up: the tool starts on the circle, so there is no initial error.
        """
        start = as_vector(start, "circle start")
        probe = cls(start, radius, period, u, v, clockwise)
        return cls(start - probe.radius * probe.u, radius, period, probe.u, probe.v, clockwise)

    @property
    def angular_speed(self) -> float:
        """ω [rad/s], negative when clockwise."""
        omega = 2.0 * np.pi / self.period
        return -omega if self.clockwise else omega

    def sample(self, times: np.ndarray) -> DesiredSamples:
        omega = self.angular_speed
        phase = omega * np.asarray(times, dtype=float)[:, None]
        cos, sin = np.cos(phase), np.sin(phase)
        r, u, v = self.radius, self.u, self.v
        position = self.centre + r * (cos * u + sin * v)
        velocity = r * omega * (-sin * u + cos * v)
        acceleration = -(omega**2) * (position - self.centre)
        return DesiredSamples(position, velocity, acceleration)

    def to_dict(self) -> dict:
        return {
            "kind": "circle",
            "centre": self.centre.tolist(),
            "radius": self.radius,
            "period": self.period,
            "u": self.u.tolist(),
            "v": self.v.tolist(),
            "clockwise": self.clockwise,
        }
