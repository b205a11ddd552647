"""The start posture does not depend on round-off: the same URDF gives the same posture everywhere.

Another OpenBLAS kernel (``OPENBLAS_CORETYPE=Prescott`` on the same numpy) changes σ_min(J) in its
last bits; before the search's steps and ties had a tolerance, that moved the iCub's chosen posture
by 0.11 rad and the A1 leg's by 0.012 rad. Here the score is given relative noise of 1e-13, that
size of round-off, and the posture must not move.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from nnac.model import posture
from nnac.model.collection import example_robot_data_arms
from nnac.model.robot import Robot

ARMS = {entry.name: entry for entry in example_robot_data_arms()}
#: The arms whose posture moved with the OpenBLAS kernel, and a 7-joint arm that rests.
TRIAL = ("icub_left_arm", "a1_leg", "panda")
#: Round-off of the score, relative [-], and how far the posture may move for it [rad].
NOISE = 1e-13
TOLERANCE = 1e-9


def _load(name: str) -> Robot:
    entry = ARMS[name]
    return Robot(entry.urdf, tool_frame=entry.tool, axes=entry.axes)


def _with_round_off(monkeypatch, seed: int) -> None:
    exact = posture.score
    rng = np.random.default_rng(seed)

    def noisy(robot, q, reach):
        return exact(robot, q, reach) * (1.0 + NOISE * rng.standard_normal())

    monkeypatch.setattr(posture, "score", noisy)


@pytest.mark.parametrize("name", TRIAL)
def test_round_off_in_the_score_does_not_move_the_start_posture(name, monkeypatch):
    reference = posture.choose_start_posture(_load(name)).q
    for seed in (1, 2):
        with monkeypatch.context() as patch:
            _with_round_off(patch, seed)
            moved = posture.choose_start_posture(_load(name)).q
        np.testing.assert_allclose(moved, reference, rtol=0, atol=TOLERANCE)


def test_near_equal_scores_tie_to_the_middle_then_the_first(planar3r):
    middle = 0.5 * (planar3r.lower_limits + planar3r.upper_limits)
    aside = middle + 0.2 * (planar3r.upper_limits - middle)
    assert posture.tie_break(planar3r, [aside, middle], [1.0, 1.0 - 1e-9]) == 1
    assert posture.tie_break(planar3r, [aside, middle], [1.0, 1.0 - 1e-3]) == 0
    assert posture.tie_break(planar3r, [middle, middle.copy()], [1.0, 1.0]) == 0


def test_ranked_keeps_the_order_of_scores_round_off_apart():
    values = np.array([0.5, 0.9, 0.9 * (1 + 1e-14), 0.9 * (1 - 1e-14), 0.7])
    assert posture.ranked(values).tolist() == [1, 2, 3, 4, 0]
    assert posture.ranked(np.array([0.2, 0.9, 0.5])).tolist() == [1, 2, 0]


def test_an_unbounded_joint_counts_from_zero_without_a_warning():
    # A continuous joint has ±inf limits: its middle is 0 and its span one radian, and the tie-break
    # (run on every arm's start-posture search) must not print NumPy's "invalid value" warning.
    class Arm:
        lower_limits = np.array([-np.inf, -1.0])
        upper_limits = np.array([np.inf, 3.0])

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        distance = posture.off_centre(Arm(), np.array([0.5, 2.0]))
    assert distance == pytest.approx(np.hypot(0.5, (2.0 - 1.0) / 4.0))
