"""What the controller measures of the simulated arm (one class per file).

A :class:`Sensor` returns the true (q, q̇); :class:`VelocityNoise` adds white noise to q̇. A new
sensor subclasses :class:`Sensor` and overrides ``read`` (and ``reset`` if it has state).
"""

from nnac.sim.sensors.base import Sensor
from nnac.sim.sensors.velocity_noise import VelocityNoise

__all__ = ["Sensor", "VelocityNoise"]
