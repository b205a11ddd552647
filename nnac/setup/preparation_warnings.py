"""What :func:`nnac.setup.preparation.prepare` warns of: a run that will go ahead, but maybe not as hoped.

Each warning is a :class:`~nnac.exceptions.NnacWarning`, given at the caller of ``prepare``
(``stacklevel=3``): missing effort or position limits in the URDF, strategy 1's uncontrolled
self-motion on a redundant arm, Coulomb friction that takes most of a motor.
"""

from __future__ import annotations

import warnings

import numpy as np

from nnac.exceptions import NnacWarning
from nnac.model.posture import StartPosture
from nnac.model.robot import Robot

#: Coulomb friction, as a share of a joint's effort limit, above which a run warns.
FRICTION_SHARE = 0.25


def warn_about_limits(robot: Robot) -> None:
    """Warn where the URDF gives no effort limit (torques are then not clipped) or no position range."""
    if robot.joints_without_effort_limit:
        warnings.warn(
            f"the URDF gives no effort limit (or 0) for {_joints(robot.joints_without_effort_limit)}: "
            "their torque is not clipped",
            NnacWarning,
            stacklevel=3,
        )
    if robot.joints_without_position_limits:
        warnings.warn(
            f"the URDF gives no position range (lower = upper) for "
            f"{_joints(robot.joints_without_position_limits)}: they are treated as unbounded",
            NnacWarning,
            stacklevel=3,
        )


def warn_about_the_self_motion(robot: Robot, start: StartPosture, paper_gains: bool) -> None:
    """Warn, once, that strategy 1 on a redundant arm leaves its self-motion uncontrolled: always
    with derived gains, and with the paper's where the self-motion is not at rest at the start."""
    if start.at_rest and paper_gains:
        return  # the paper's own set-up: its strategy 1, whose self-motion its fig. 2 shows
    rest = (
        "it is at rest there, but nothing holds it once the tool moves"
        if start.at_rest
        else "it is not at rest there, so the arm will fall along it"
    )
    text = (
        f"strategy 1 leaves the self-motion of {robot.name} ({robot.n - robot.m} redundant "
        f"joint(s)) to gravity and inertia, as the paper says (τ = Jᵀu): gravity along it, "
        f"N Nᵀg, is {100 * start.null_space_gravity:.0f} % of an effort limit at the start and "
        f"{rest}; expect it to drift, to a joint stop on most arms; strategy 2 controls it"
    )
    warnings.warn(
        NnacWarning(
            text + ' (strategy "augmented")', command_line=text + " (--strategy augmented)"
        ),
        stacklevel=3,
    )


def warn_about_friction(robot: Robot) -> None:
    """Warn where the URDF's Coulomb friction takes most of a motor."""
    friction = robot.coulomb_friction / robot.effort_limits
    joint = int(np.argmax(friction))
    if friction[joint] > FRICTION_SHARE:
        warnings.warn(
            f"the URDF's Coulomb friction of joint {robot.joint_names[joint]!r} "
            f"({robot.coulomb_friction[joint]:.3g} N·m) is {100 * friction[joint]:.0f} % of its "
            "effort limit: little is left to move and control it, expect clipped torques",
            NnacWarning,
            stacklevel=3,
        )


def _joints(names) -> str:
    shown = ", ".join(repr(n) for n in names[:6])
    return (
        f"joint {shown}"
        if len(names) == 1
        else f"joints {shown}" + (" …" if len(names) > 6 else "")
    )
