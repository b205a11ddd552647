"""The robot a saved log names: what a replay, an exported page or a notebook view of a log from disk
draws it on.

A log's metadata keeps the scenario's robot (a catalog name or a URDF path), its tool frame, task
axes, locked joints and whether the task is a pose (:func:`logged_robot`); :func:`robot_of_log` loads
that robot.
"""

from __future__ import annotations

from nnac.checks import shown
from nnac.exceptions import ConfigurationError
from nnac.model.orientation import ORIENTATIONS
from nnac.model.robot import Robot
from nnac.sim.log import SimulationLog


def logged_robot(meta: dict, option: str = "--robot") -> tuple:
    """(name, tool, axes, locked joints, orientation) of the robot a log's metadata names, each
    checked: ``Robot.load``'s arguments (a pose task's log says ``orientation = "full"``).

    Args:
        meta: The log's metadata (``SimulationLog.metadata``).
        option: How the caller names the robot instead, for the error's text (``--robot`` on
            the command line, ``robot=`` in Python).

    Raises:
        ConfigurationError: a log that does not say its robot, or says it in the wrong types.
    """
    scenario = meta.get("scenario", {})
    scenario = scenario if isinstance(scenario, dict) else {}
    name = scenario.get("robot") or meta.get("urdf")
    tool, axes, locked = meta.get("tool_frame"), meta.get("axes"), scenario.get("locked_joints")
    orientation = meta.get("orientation", "none")
    if not name:
        raise ConfigurationError(option, f"the log does not say its robot; name it with {option}")
    texts = {"robot": name, "tool_frame": tool, "axes": axes}
    for key, value in texts.items():
        if value is not None and not isinstance(value, str):
            raise ConfigurationError(
                option,
                f"the log's {key} is {shown(value)}, not a name: name the robot with {option}",
            )
    if locked is not None and not (
        isinstance(locked, dict)
        and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in locked.values())
    ):
        raise ConfigurationError(
            option, f"the log's locked joints {shown(locked)} are not joint = value"
        )
    if not isinstance(orientation, str) or orientation not in ORIENTATIONS:
        raise ConfigurationError(
            option,
            f"the log's orientation is {shown(orientation)}, not one of {', '.join(ORIENTATIONS)}",
        )
    return name, tool, axes, locked, orientation


def robot_of_log(log: SimulationLog, option: str = "robot=") -> Robot:
    """The robot ``log`` was run on, loaded from what its metadata says (:func:`logged_robot`).

    Raises:
        ConfigurationError: a log that does not say its robot usably.
        UnknownRobotError, UrdfError: a robot that is no longer where the log says.
    """
    return Robot.load(*logged_robot(log.metadata, option))
