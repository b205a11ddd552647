"""A scenario's desired path, from its ``[trajectory]`` table, for an arm and a start posture.

:func:`build_trajectory` builds the circle or line the table describes (placed by
:mod:`nnac.setup.placement` where its radius or plane is ``"auto"``) and, for a pose task, its orientation
profile; :func:`path_given` says whether the table asks for a path of its own or the default one.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from nnac.checks import boolean, check_keys, shown
from nnac.exceptions import ConfigurationError
from nnac.model.robot import Robot
from nnac.setup import placement
from nnac.trajectories import (
    Circle,
    ConstantOrientation,
    MinimumJerkLine,
    MinimumJerkSlerp,
    OrientationProfile,
    PoseTrajectory,
    Trajectory,
)

TRAJECTORY_KINDS = ("circle", "line")
#: The keys of each trajectory kind.
ORIENTATION_KEYS = {"orientation_goal", "orientation_duration", "orientation_delay"}
TRAJECTORY_KEYS = {
    "circle": {"radius", "period", "plane", "centre", "u", "v", "clockwise", *ORIENTATION_KEYS},
    "line": {"goal", "offset", "start", "duration", "delay", *ORIENTATION_KEYS},
}
#: The value that lets nnac choose (a radius, a plane).
AUTO = "auto"


def path_given(spec: dict) -> bool:
    """Whether the ``[trajectory]`` table ``spec`` asks for a path of its own, rather than the
    default one that :mod:`nnac.setup.placement` sizes and places around the arm's start (radius and
    plane auto)."""
    fixed = {"centre", "u", "v"} & set(spec)
    return not (
        spec.get("kind", "circle") == "circle"
        and spec.get("radius", AUTO) == AUTO
        and spec.get("plane") == AUTO
        and not fixed
    )


def build_trajectory(spec: dict, robot: Robot, q0: np.ndarray) -> Trajectory:
    """The desired trajectory that the ``[trajectory]`` table ``spec`` describes for ``robot``
    starting from q0 [rad], (n,); for a pose task, with its orientation profile.

    Raises:
        ConfigurationError: an unknown kind or key, or a value of the wrong kind.
        TrajectoryError: where placement finds no path that suits the arm from q0.
    """
    spec = dict(spec)
    turn = {key: spec.pop(key) for key in ORIENTATION_KEYS & set(spec)}
    trajectory = _position_trajectory(robot, spec, q0)
    if robot.m == robot.position_rows:
        if turn:
            raise ConfigurationError(
                f"trajectory.{sorted(turn)[0]}", 'needs a pose task ([robot] task = "pose")'
            )
        return trajectory
    if isinstance(trajectory, PoseTrajectory):  # placed: at the start orientation already
        trajectory = trajectory.position
    return PoseTrajectory(trajectory, _orientation(robot, turn, q0))


def _orientation(robot: Robot, turn: dict, q0: np.ndarray) -> OrientationProfile:
    start = pin.log3(robot.tool_rotation(q0))
    if "orientation_goal" not in turn:
        if turn:
            raise ConfigurationError(
                f"trajectory.{sorted(turn)[0]}", "needs trajectory.orientation_goal"
            )
        return ConstantOrientation(start)
    return MinimumJerkSlerp(start, turn["orientation_goal"],
                            turn.get("orientation_duration", 2.0),
                            turn.get("orientation_delay", 0.0))  # fmt: skip


def _position_trajectory(robot: Robot, spec: dict, q0: np.ndarray) -> Trajectory:
    kind = spec.pop("kind", "circle")
    if kind not in TRAJECTORY_KEYS:
        raise ConfigurationError(
            "trajectory.kind", f"unknown {shown(kind)}; valid: {', '.join(TRAJECTORY_KINDS)}"
        )
    check_keys(spec, TRAJECTORY_KEYS[kind], f"[trajectory] ({kind})")
    start = robot.position(q0)[: robot.position_rows]
    if kind == "circle":
        radius, period = spec.get("radius", AUTO), spec.get("period", placement.PERIOD)
        fixed = {"centre", "u", "v"} & set(spec)
        if spec.get("plane") == AUTO and not fixed:
            if robot.position_rows < 2:  # one axis: no circle, a line along it instead
                return placement.place_line(robot, q0)[0]
            size = None if radius == AUTO else radius
            return placement.place_circle(robot, q0, size, period)[0]
        if spec.get("plane", AUTO) != AUTO:
            raise ConfigurationError("trajectory.plane", "must be 'auto' (or give u and v)")
        if radius == AUTO:
            radius = placement.default_radius(robot)
        args = dict(
            radius=radius,
            period=period,
            u=spec.get("u"),
            v=spec.get("v"),
            clockwise=boolean(spec.get("clockwise", False), "trajectory.clockwise"),
        )
        if "centre" in spec:
            return Circle(spec["centre"], **args)
        return Circle.starting_at(start, **args)
    line_start = np.asarray(spec.get("start", start), dtype=float)
    if "goal" in spec and "offset" in spec:
        raise ConfigurationError("trajectory", "give a line's goal or its offset, not both")
    if "goal" in spec:
        goal = spec["goal"]
    else:  # default: toward −(first task axis), as far as the default circle's radius
        default = -placement.default_radius(robot) * np.eye(robot.position_rows)[0]
        goal = line_start + np.asarray(spec.get("offset", default), dtype=float)
    return MinimumJerkLine(line_start, goal, spec.get("duration", 2.0), spec.get("delay", 0.0))
