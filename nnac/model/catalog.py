"""Robots nnac knows by name: the arm it ships and the serial arms of example-robot-data.

A name resolves to a :class:`RobotSpec`: the URDF file, the tool frame, the default task axes, the
joints to lock (a gripper's fingers) and a start posture. :func:`resolve` is what
:meth:`nnac.Robot.load` uses; ``nnac info --list`` lists every name.

The presets (:func:`preset_names`: planar3r, panda, ur5, xarm7) have joints to lock and a start
posture picked by hand, and a preset scenario (:mod:`nnac.setup.presets`). The other arms of
example-robot-data say only which file, which frame and which task axes (the table that
:mod:`nnac.model.collection` lists too): nnac locks the joints off the base→tool chain itself and chooses
their start posture from the URDF.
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
        return Path(__file__).resolve().parents[2] / "robots"  # nnac/model/catalog.py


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


# name -> (file under robots/, tool frame, axes, locked joints, start posture [rad])
_SHIPPED = {
    "planar3r": ("planar3r.urdf", "tool", "xz", {}, (0.3, 0.9, 0.9)),
}
# name, file under example-robot-data/robots, tool frame, axes. Joints off the base→tool chain (a
# gripper's, the other arm's, a mobile base's) are locked by nnac itself.
_EXAMPLE_ROBOT_DATA = (
    ("ur3", "ur_description/urdf/ur3_robot.urdf", "tool0", "xyz"),
    ("ur3_limited", "ur_description/urdf/ur3_joint_limited_robot.urdf", "tool0", "xyz"),
    ("ur5", "ur_description/urdf/ur5_robot.urdf", "tool0", "xyz"),
    ("ur10", "ur_description/urdf/ur10_robot.urdf", "tool0", "xyz"),
    ("ur10_limited", "ur_description/urdf/ur10_joint_limited_robot.urdf", "tool0", "xyz"),
    ("panda", "panda_description/urdf/panda.urdf", "panda_hand_tcp", "xyz"),
    ("xarm7", "xarm_description/urdf/xarm7.urdf", "link_eef", "xyz"),
    ("kinova", "kinova_description/robots/kinova.urdf", "j2s6s200_end_effector", "xyz"),
    ("so101", "so_arm_description/urdf/so101.urdf", "gripper_frame_link", "xyz"),
    ("so100", "so_arm_description/urdf/so100.urdf", "gripper", "xyz"),
    ("z1", "z1_description/urdf/z1.urdf", "gripperStator", "xyz"),
    ("talos_left_arm", "talos_data/robots/talos_left_arm.urdf", "gripper_left_base_link", "xyz"),
    ("baxter_left_arm", "baxter_description/urdf/baxter.urdf", "left_gripper", "xyz"),
    ("tiago_arm", "tiago_description/robots/tiago.urdf", "arm_tool_link", "xyz"),
    ("pr2_right_arm", "pr2_description/urdf/pr2.urdf", "r_gripper_tool_frame", "xyz"),
    (
        "anymal_kinova_arm",
        "anymal_b_simple_description/robots/anymal-kinova.urdf",
        "j2s6s200_end_effector",
        "xyz",
    ),
    ("b1_z1_arm", "b1_description/urdf/b1-z1.urdf", "gripperStator", "xyz"),
    ("centauro_arm", "centauro_description/urdf/centauro.urdf", "arm1_8", "xyz"),
    ("icub_left_arm", "icub_description/robots/icub_reduced.urdf", "l_hand", "xyz"),
    ("romeo_left_arm", "romeo_description/urdf/romeo_small.urdf", "l_wrist", "xyz"),
    (
        "hextilt_arm",
        "hextilt_description/urdf/hextilt_flying_arm_5.urdf",
        "flying_arm_5__gripper",
        "xyz",
    ),
    ("finger_edu", "finger_edu_description/robots/finger_edu.urdf", "finger_tip_link", "xyz"),
    (
        "allegro_index",
        "allegro_hand_description/urdf/allegro_right_hand.urdf",
        "link_3.0_tip",
        "xyz",
    ),
    ("solo12_leg", "solo_description/robots/solo12.urdf", "FL_FOOT", "xyz"),
    ("a1_leg", "a1_description/urdf/a1.urdf", "FR_foot", "xyz"),
    ("twodofs", "asr_twodof_description/urdf/TwoDofs.urdf", "Tip", "xy"),
    (
        "double_pendulum",
        "double_pendulum_description/urdf/double_pendulum_simple.urdf",
        "link3",
        "yz",
    ),
    (
        "borinot_arm",
        "borinot_description/urdf/borinot_flying_arm_2.urdf",
        "flying_arm_2__ee",
        "xz",
    ),
)
_BY_NAME = {name: (file, tool, axes) for name, file, tool, axes in _EXAMPLE_ROBOT_DATA}
# what the presets of example-robot-data add: locked joints [rad or m], start posture [rad]
_HAND_PICKED = {
    "panda": (
        {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0},
        (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785),
    ),
    "ur5": ({}, (0.0, -1.2, 1.6, -1.97, -1.57, 0.0)),
    "xarm7": ({}, (0.0, -0.3, 0.0, 0.8, 0.0, 1.1, 0.0)),
}


def preset_names() -> list[str]:
    """The names with joints to lock and a start posture picked by hand (and a preset scenario)."""
    return list(_SHIPPED) + list(_HAND_PICKED)


def example_robot_data_names() -> list[str]:
    """The serial arms of example-robot-data, in the order of :mod:`nnac.model.collection`."""
    return [entry[0] for entry in _EXAMPLE_ROBOT_DATA]


def robot_names() -> list[str]:
    """Every name :func:`resolve` accepts: the presets, then example-robot-data's other arms."""
    presets = preset_names()
    return presets + [name for name in example_robot_data_names() if name not in presets]


def resolve(name: str) -> RobotSpec:
    """The spec of a named robot: a preset's as picked by hand; for another arm of
    example-robot-data its file, tool frame and axes, no locked joints and no start posture (None).

    Raises:
        NnacError: for an arm of example-robot-data when that package is not installed.
        UnknownRobotError: if ``name`` is not in :func:`robot_names`.
    """
    if name in _SHIPPED:
        file, tool, axes, locked, start = _SHIPPED[name]
        return RobotSpec(name, shipped_robots_dir() / file, tool, axes, dict(locked), (), start)
    if name in _BY_NAME:
        file, tool, axes = _BY_NAME[name]
        locked, start = _HAND_PICKED.get(name, ({}, None))
        share = example_robot_data_dir()
        return RobotSpec(name, _erd(file), tool, axes, dict(locked), (share,), start)
    raise UnknownRobotError(name, sorted(robot_names()))
