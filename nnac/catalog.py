"""Robots nnac knows by name: the arm it ships and arms from example-robot-data.

A name resolves to a :class:`RobotSpec`: the URDF file, the tool frame, the default task axes and the
joints to lock (a gripper's fingers). :func:`resolve` is what :meth:`nnac.Robot.load` uses.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import metadata, resources
from pathlib import Path

from nnac.exceptions import NnacError, UnknownRobotError


@dataclass(frozen=True)
class RobotSpec:
    """How to load one named robot.

    Attributes:
        name: The catalog name.
        urdf: The URDF file.
        tool_frame: The frame whose position the task controls.
        axes: Default task axes (``"xz"`` for the planar arm, ``"xyz"`` for a position task).
        locked_joints: Joints removed from the model, at these positions [rad or m].
        package_dirs: Folders against which ``package://`` URIs in the file resolve.
        start: A start posture away from singularities and joint limits [rad], or None.
    """

    name: str
    urdf: Path
    tool_frame: str
    axes: str
    locked_joints: dict[str, float] = field(default_factory=dict)
    package_dirs: tuple[Path, ...] = ()
    start: tuple[float, ...] | None = None


def shipped_robots_dir() -> Path:
    """The folder of URDF files that nnac ships (the repository's ``robots/``).

    Installed, it is the package data ``nnac._robots``; imported from a source checkout (the
    repository folder first on ``sys.path``), it is ``robots/`` beside ``nnac/``.
    """
    try:
        return Path(str(resources.files("nnac._robots")))
    except ModuleNotFoundError:
        return Path(__file__).resolve().parent.parent / "robots"


def example_robot_data_dir() -> Path:
    """The ``share`` folder of the example-robot-data wheel (parent of ``example-robot-data/``).

    Raises:
        NnacError: if the example-robot-data package is not installed.
    """
    try:
        distribution = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError:
        raise NnacError(
            "the example-robot-data package is not installed (pip install example-robot-data)"
        ) from None
    return Path(str(distribution.locate_file("cmeel.prefix/share")))


def _erd(relative: str) -> Path:
    return example_robot_data_dir() / "example-robot-data" / "robots" / relative


# name -> (where the file is, tool frame, axes, locked joints, start posture [rad])
_SHIPPED = {
    "planar3r": ("planar3r.urdf", "tool", "xz", {}, (0.3, 0.9, 0.9)),
}
_EXAMPLE_ROBOT_DATA = {
    "panda": (
        "panda_description/urdf/panda.urdf",
        "panda_hand_tcp",
        "xyz",
        {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0},
        (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785),
    ),
    "ur5": (
        "ur_description/urdf/ur5_robot.urdf",
        "tool0",
        "xyz",
        {},
        (0.0, -1.2, 1.6, -1.97, -1.57, 0.0),
    ),
    "xarm7": (
        "xarm_description/urdf/xarm7.urdf",
        "link_eef",
        "xyz",
        {},
        (0.0, -0.3, 0.0, 0.8, 0.0, 1.1, 0.0),
    ),
}


def robot_names() -> list[str]:
    """Every name :func:`resolve` accepts."""
    return list(_SHIPPED) + list(_EXAMPLE_ROBOT_DATA)


def resolve(name: str) -> RobotSpec:
    """The spec of a named robot.

    Raises:
        UnknownRobotError: if ``name`` is not in :func:`robot_names`.
    """
    if name in _SHIPPED:
        file, tool, axes, locked, start = _SHIPPED[name]
        return RobotSpec(name, shipped_robots_dir() / file, tool, axes, dict(locked), (), start)
    if name in _EXAMPLE_ROBOT_DATA:
        file, tool, axes, locked, start = _EXAMPLE_ROBOT_DATA[name]
        share = example_robot_data_dir()
        return RobotSpec(name, _erd(file), tool, axes, dict(locked), (share,), start)
    raise UnknownRobotError(name, robot_names())
