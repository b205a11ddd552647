"""The derived start postures, paths and gains of a fixed set of arms match the committed reference.

A dependency or code change that moves them fails here. Where a change means to move them,
regenerate the reference on purpose (``python benchmarks/derived_reference.py``) and say so.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
from derived_reference import DEFAULT_OUT, derive, trial_arms

#: How far a derived posture may move [rad], and a gain or scale change (relative).
POSTURE_TOLERANCE = 1e-6
GAIN_TOLERANCE = 1e-6
REFERENCE = json.loads(DEFAULT_OUT.read_text(encoding="utf-8"))
REGENERATE = "if the change is meant to move it: python benchmarks/derived_reference.py"


@pytest.fixture(scope="module")
def entries(tmp_path_factory) -> dict:
    return {entry.name: entry for entry in trial_arms(tmp_path_factory.mktemp("arms"))}


def test_the_reference_covers_the_trial_set(entries):
    assert sorted(REFERENCE["arms"]) == sorted(entries)


@pytest.mark.parametrize("name", sorted(REFERENCE["arms"]))
def test_the_derived_posture_path_and_gains_match_the_reference(name, entries):
    expected, derived = REFERENCE["arms"][name], derive(entries[name])
    assert set(derived) == set(expected), f"{name}: {REGENERATE}"
    if "refused" in expected:
        assert derived["refused"] == expected["refused"]
        return
    assert derived["strategy"] == expected["strategy"]
    np.testing.assert_allclose(derived["q0"], expected["q0"], rtol=0, atol=POSTURE_TOLERANCE,
                               err_msg=f"{name}'s start posture moved; {REGENERATE}")  # fmt: skip
    for key in sorted(set(expected) - {"strategy", "q0"}):
        np.testing.assert_allclose(derived[key], expected[key], rtol=GAIN_TOLERANCE,
                                   err_msg=f"{name}'s {key} moved; {REGENERATE}")  # fmt: skip
