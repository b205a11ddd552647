"""Shared fixtures: robots are loaded once per test session."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from nnac import Robot
from nnac.criteria import RedundancyCriterion


@functools.cache
def load_robot(name: str) -> Robot:
    """A catalog robot, loaded once and shared (tests must not mutate it)."""
    return Robot.load(name)


@pytest.fixture
def planar3r() -> Robot:
    return load_robot("planar3r")


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


def random_configuration(robot: Robot, rng: np.random.Generator, spread: float = 1.5) -> np.ndarray:
    """A random configuration inside the joint limits (and within ±spread rad)."""
    low = np.maximum(robot.lower_limits, -spread)
    high = np.minimum(robot.upper_limits, spread)
    return rng.uniform(low, high)


class ElbowAt(RedundancyCriterion):
    """Ω = ½ (q₂ − 1.2)²: a user's own criterion (nnac cannot rebuild it from a log's description)."""

    def value(self, q):
        return 0.5 * (q[1] - 1.2) ** 2

    def gradient(self, q):
        gradient = np.zeros_like(q)
        gradient[1] = q[1] - 1.2
        return gradient
