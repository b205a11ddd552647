"""Bad input to the robot layer gets the library's error, naming the file and the element."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from nnac import (
    FrameNotFoundError,
    JointNotFoundError,
    NnacError,
    Robot,
    ShapeError,
    TaskAxesError,
    UnknownRobotError,
    UrdfError,
)
from nnac.model.catalog import resolve

INERTIAL = (
    '<inertial><mass value="1"/>'
    '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>'
)


def _joint(name, parent, child, kind="revolute", xyz="0.3 0 0"):
    limit = '<limit lower="-3" upper="3" effort="10" velocity="5"/>' if kind == "revolute" else ""
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}"/><axis xyz="0 0 1"/>{limit}</joint>'
    )


def _link(name):
    return f'<link name="{name}">{INERTIAL}</link>'


def write(tmp_path: Path, body: str, name: str = "arm.urdf") -> Path:
    path = tmp_path / name
    path.write_text(f'<?xml version="1.0"?>\n<robot name="arm">{body}</robot>\n')
    return path


def branching(tmp_path: Path) -> Path:
    """base → a → {b (via jb), c (via jc)}: a tree with two movable branches."""
    body = (
        _link("base")
        + _link("a")
        + _link("b")
        + _link("c")
        + _joint("ja", "base", "a")
        + _joint("jb", "a", "b")
        + _joint("jc", "a", "c")
    )
    return write(tmp_path, body)


def test_every_error_is_an_nnac_error():
    for error in (UrdfError, FrameNotFoundError, JointNotFoundError, TaskAxesError, ShapeError):
        assert issubclass(error, NnacError)


def test_missing_file(tmp_path):
    path = tmp_path / "nowhere.urdf"
    with pytest.raises(UrdfError, match=re.escape(f"{path}: no such URDF file")) as info:
        Robot(path)
    assert info.value.path == path


def test_malformed_xml_names_line_and_column(tmp_path):
    path = tmp_path / "broken.urdf"
    path.write_text('<robot name="x">\n  <link name="a">\n</robot>\n')
    with pytest.raises(UrdfError, match=r"broken\.urdf: malformed XML at line 3, column \d+"):
        Robot(path)


def test_root_element_must_be_robot(tmp_path):
    path = tmp_path / "sdf.urdf"
    path.write_text('<sdf version="1.6"><model name="m"/></sdf>')
    with pytest.raises(UrdfError, match=r"the root element is <sdf>, not <robot>"):
        Robot(path)


def test_joint_naming_a_missing_link(tmp_path):
    path = write(tmp_path, _link("base") + _joint("j1", "base", "ghost"))
    with pytest.raises(
        UrdfError, match=r"joint 'j1' names child link 'ghost', which is not defined"
    ) as info:
        Robot(path)
    assert info.value.element == "j1"


def test_disconnected_links_have_no_path_from_the_base(tmp_path):
    body = _link("base") + _link("a") + _link("island") + _joint("j1", "base", "a")
    with pytest.raises(UrdfError, match=r"2 links have no parent \('base', 'island'\)"):
        Robot(write(tmp_path, body), tool_frame="a", axes="x")


def test_revolute_joint_without_limits(tmp_path):
    body = (
        _link("base")
        + _link("a")
        + ('<joint name="j1" type="revolute"><parent link="base"/><child link="a"/></joint>')
    )
    with pytest.raises(UrdfError, match=r"revolute joint 'j1' has no <limit> element"):
        Robot(write(tmp_path, body))


def test_floating_base_is_refused(tmp_path):
    body = _link("world") + _link("a") + _link("b") + _joint("float", "world", "a", "floating")
    body += _joint("j1", "a", "b")
    with pytest.raises(
        UrdfError, match=r"joint 'float' is floating: nnac controls fixed-base serial arms"
    ):
        Robot(write(tmp_path, body), tool_frame="b", axes="x")


def test_unknown_tool_frame_lists_the_frames(tmp_path):
    body = _link("base") + _link("a") + _joint("j1", "base", "a")
    with pytest.raises(
        FrameNotFoundError, match=r"no frame named 'hand'; frames that exist: 'base', 'a', 'j1'"
    ) as info:
        Robot(write(tmp_path, body), tool_frame="hand", axes="x")
    assert info.value.available == ["base", "a", "j1"]


def test_branching_tree_needs_a_tool_frame(tmp_path):
    with pytest.raises(
        UrdfError,
        match=r"the kinematic tree branches, so there is no single tool frame; .*leaf links: 'b', 'c'",
    ):
        Robot(branching(tmp_path), axes="x")


def test_a_joint_off_the_tools_chain_is_locked_at_its_neutral_value(tmp_path):
    robot = Robot(branching(tmp_path), tool_frame="b", axes="x")
    assert robot.joint_names == ("ja", "jb") and robot.auto_locked == {"jc": 0.0}


def test_locking_the_other_branch_makes_it_serial(tmp_path):
    robot = Robot(branching(tmp_path), tool_frame="b", axes="xy", locked_joints={"jc": 0.1})
    assert robot.joint_names == ("ja", "jb")


def test_locking_an_unknown_joint(tmp_path):
    with pytest.raises(
        JointNotFoundError, match=r"no joint named 'jx'; joints that exist: 'ja', 'jb', 'jc'"
    ):
        Robot(branching(tmp_path), tool_frame="b", axes="x", locked_joints={"jx": 0.0})


def test_locking_a_fixed_joint(tmp_path):
    body = _link("base") + _link("a") + _link("tip") + _joint("j1", "base", "a")
    body += _joint("t", "a", "tip", "fixed")
    with pytest.raises(
        JointNotFoundError, match=r"cannot lock fixed joint 't'; joints that exist: 'j1'"
    ):
        Robot(write(tmp_path, body), tool_frame="tip", axes="x", locked_joints={"t": 0.0})


@pytest.mark.parametrize(
    ("axes", "message"),
    [
        ("xw", r"task axes 'xw': unknown axis 'w' \(valid axes: 'x', 'y', 'z'\)"),
        ("xx", r"task axes 'xx': an axis is repeated"),
        ("", r"task axes '': give at least one axis"),
        ("xyz", r"task axes 'xyz': 3 task axes but only 2 joints between the base and 'b'"),
    ],
)
def test_bad_task_axes(tmp_path, axes, message):
    with pytest.raises(TaskAxesError, match=message):
        Robot(branching(tmp_path), tool_frame="b", axes=axes, locked_joints={"jc": 0.0})


def test_unknown_robot_name_lists_known_ones():
    with pytest.raises(
        UnknownRobotError,
        match=r"unknown robot 'pandaa'; known robots: a1_leg, .*, kinova, panda, planar3r, .*, "
        r"xarm7, z1 \(nnac info --list describes each\), or give the path of a URDF file$",
    ):
        Robot.load("pandaa")


def test_configuration_shape_is_checked(planar3r):
    with pytest.raises(ShapeError, match=r"q: expected shape \(3,\), got \(2,\)"):
        planar3r.check_configuration([0.0, 1.0])


def test_catalog_spec_points_at_existing_files():
    for name in ("planar3r", "panda", "ur5", "xarm7"):
        assert resolve(name).urdf.is_file()
