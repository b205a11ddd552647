"""Desired trajectories: positions and their derivatives against finite differences."""

from __future__ import annotations

import numpy as np
import pytest

from nnac import ConfigurationError
from nnac.trajectories import Circle, Lissajous, MinimumJerkLine


def _check_derivatives(trajectory, times, step=1e-5):
    _, v, a = trajectory.sample(times)
    p_plus, v_plus, _ = trajectory.sample(times + step)
    p_minus, v_minus, _ = trajectory.sample(times - step)
    np.testing.assert_allclose(v, (p_plus - p_minus) / (2 * step), atol=1e-7)
    np.testing.assert_allclose(a, (v_plus - v_minus) / (2 * step), atol=1e-6)


def test_circle_is_the_papers_counter_clockwise_circle():
    circle = Circle([0.3, 0.8], 0.2, 5.0)
    times = np.linspace(0, 10, 101)
    p, _, _ = circle.sample(times)
    omega = 2 * np.pi / 5
    expected = np.stack(
        [0.3 + 0.2 * np.cos(omega * times), 0.8 + 0.2 * np.sin(omega * times)], axis=1
    )
    np.testing.assert_allclose(p, expected, atol=1e-15)
    _check_derivatives(circle, times)


def test_circle_starting_at_the_tool_has_its_centre_r_in_minus_u():
    start = np.array([0.47, 0.78])
    circle = Circle.starting_at(start, 0.2, 5.0)
    np.testing.assert_allclose(circle.centre, [0.27, 0.78])
    np.testing.assert_allclose(circle.at(0.0).position, start, atol=1e-15)


def test_circle_in_a_tilted_plane_of_a_3d_task():
    u = np.array([1.0, 0.0, 0.0])
    v = np.array([0.0, 1.0, 1.0]) / np.sqrt(2)
    circle = Circle([0.5, 0.0, 0.4], 0.1, 4.0, u=u, v=v, clockwise=True)
    times = np.linspace(0, 4, 41)
    p, _, _ = circle.sample(times)
    np.testing.assert_allclose(np.linalg.norm(p - circle.centre, axis=1), 0.1, atol=1e-14)
    assert circle.sample(np.array([1.0]))[0][0] @ v < circle.centre @ v  # clockwise: −v first
    _check_derivatives(circle, times)


def test_minimum_jerk_line_starts_and_ends_at_rest():
    line = MinimumJerkLine([0.0, 0.0], [0.3, -0.1], 2.0, delay=0.5)
    p, v, a = line.sample(np.array([0.0, 0.5, 2.5, 3.0]))
    np.testing.assert_allclose(p[:2], 0.0)
    np.testing.assert_allclose(p[2:], [[0.3, -0.1]] * 2, atol=1e-15)
    np.testing.assert_allclose(v, 0.0, atol=1e-15)
    np.testing.assert_allclose(a, 0.0, atol=1e-15)
    mid = line.at(1.5)
    np.testing.assert_allclose(mid.position, [0.15, -0.05])  # symmetric profile
    np.testing.assert_allclose(np.linalg.norm(mid.velocity), 1.875 * np.hypot(0.3, 0.1) / 2.0)
    _check_derivatives(line, np.linspace(0.6, 2.4, 37))


def test_lissajous_passes_its_start_and_matches_its_derivatives():
    figure = Lissajous([0.3, 0.8], [0.1, 0.05], [1.3, 2.1], phases=[0.4, 0.0])
    np.testing.assert_allclose(figure.at(0.0).position, [0.3, 0.8], atol=1e-15)
    _check_derivatives(figure, np.linspace(0, 10, 101))
    with pytest.raises(ConfigurationError, match=r"lissajous frequencies: must be > 0 rad/s"):
        Lissajous([0, 0], [0.1, 0.1], [1.0, 0.0])


@pytest.mark.parametrize(
    ("build", "message"),
    [
        (lambda: Circle([0.0, 0.0], -0.1, 5.0), r"circle radius: must be > 0 m, got -0.1"),
        (lambda: Circle([0.0, 0.0], 0.1, 0.0), r"circle period: must be > 0 s, got 0.0"),
        (lambda: Circle([0.0], 0.1, 1.0), r"circle: needs a task of at least two axes"),
        (
            lambda: Circle([0, 0, 0], 0.1, 1.0, u=[1, 0, 0], v=[1, 1, 0]),
            r"u and v must be orthonormal",
        ),
        (lambda: Circle([0.0, np.nan], 0.1, 1.0), r"circle centre: has a non-finite entry"),
        (
            lambda: MinimumJerkLine([0, 0], [1, 1, 1], 1.0),
            r"line goal: expected shape \(2,\), got \(3,\)",
        ),
        (lambda: MinimumJerkLine([0, 0], [1, 1], -1.0), r"line duration: must be > 0 s"),
    ],
)
def test_bad_trajectory_parameters(build, message):
    with pytest.raises(ConfigurationError, match=message):
        build()
