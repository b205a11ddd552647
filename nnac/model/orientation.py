"""Orientation rows of a pose task: rotation vectors, and their differences on SO(3).

A pose task's orientation coordinates are rotation vectors r = log₃(R) in world axes [rad]; the
error between two orientations is never r₁ − r₂ (which jumps where a rotation vector wraps at a
rotation of π) but log₃(R₁R₂ᵀ), continuous and of norm at most π.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from nnac.checks import shown
from nnac.exceptions import ConfigurationError

#: What a task controls of the tool's orientation: nothing, all of it (a pose task, 3 rows), or its
#: approach axis (2 rows, the rotation about the axis left free: :mod:`nnac.model.approach_axis`).
ORIENTATIONS = {"none": 0, "full": 3, "axis": 2}


def check_orientation(orientation) -> str:
    """``orientation`` checked against :data:`ORIENTATIONS`.

    Raises:
        ConfigurationError: for an unknown one.
    """
    if orientation not in ORIENTATIONS:
        raise ConfigurationError(
            "orientation", f"unknown {shown(orientation)}; valid: {', '.join(ORIENTATIONS)}"
        )
    return orientation


def rotation_difference(target: np.ndarray, current: np.ndarray) -> np.ndarray:
    """log₃(exp₃(target) exp₃(current)ᵀ) [rad], (3,): the world-axes rotation vector that turns the
    rotation written ``current`` into the one written ``target`` (both rotation vectors)."""
    return pin.log3(pin.exp3(np.asarray(target, float)) @ pin.exp3(np.asarray(current, float)).T)


def desired_rotation(error: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    """R_d from the orientation error e_o = log₃(R R_dᵀ) [rad], (3,), and R, (3, 3):
    R_d = exp₃(e_o)ᵀ R (what a log keeps is enough to draw the desired frame)."""
    return pin.exp3(np.asarray(error, float)).T @ np.asarray(rotation, float)
