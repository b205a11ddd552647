"""Arms by name: every arm of nnac.model.collection resolves and loads by its name, ``nnac info --list``
lists them all, and an unknown name says where to look."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import pytest
from conftest import load_robot

from nnac import Robot
from nnac.app.cli import main
from nnac.exceptions import ConfigurationError, NnacError, UnknownRobotError
from nnac.model import catalog, posture
from nnac.model.catalog import preset_names, resolve, robot_names
from nnac.model.collection import example_robot_data_arms
from nnac.model.reach import reach
from nnac.setup.presets import ROBOT_PRESETS
from nnac.setup.scenario_file import load_scenario
from nnac.sweep.spec import spec_from_tables

COLLECTION = example_robot_data_arms()


@pytest.fixture
def no_posture_chosen(monkeypatch):
    """Choosing a start posture (seconds per arm) fails the test: loading and listing never do it."""

    def refuse(robot, *args, **kwargs):
        raise AssertionError(f"a start posture was chosen for {robot.name}")

    monkeypatch.setattr(posture, "choose_start_posture", refuse)


def _load(name: str, **overrides) -> Robot:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # three files of example-robot-data warn on their inertias
        return Robot.load(name, **overrides)


@pytest.mark.parametrize("entry", COLLECTION, ids=lambda entry: entry.name)
def test_every_collection_arm_resolves_and_loads_by_name(entry, no_posture_chosen):
    spec = resolve(entry.name)
    assert spec.urdf == entry.urdf and spec.urdf.is_file()
    assert (spec.tool_frame, spec.axes) == (entry.tool, entry.axes)
    robot = _load(entry.name)
    assert (robot.name, robot.tool_frame, robot.axes) == (entry.name, entry.tool, entry.axes)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        by_path = Robot(entry.urdf, tool_frame=entry.tool, axes=entry.axes)
    assert robot.joint_names == by_path.joint_names  # the same chain as the collection's own
    if entry.name not in preset_names():
        assert spec.start is None and spec.locked_joints == {} and not robot.start_given


def test_the_presets_keep_their_hand_picked_entries():
    assert preset_names() == ["planar3r", "panda", "ur5", "xarm7"] == list(ROBOT_PRESETS)
    assert robot_names()[:4] == preset_names()
    assert len(set(robot_names())) == len(robot_names())
    assert set(robot_names()) == set(preset_names()) | {entry.name for entry in COLLECTION}
    planar3r, panda, ur5, xarm7 = (resolve(name) for name in preset_names())
    assert (planar3r.tool_frame, planar3r.axes, planar3r.start) == ("tool", "xz", (0.3, 0.9, 0.9))
    assert panda.tool_frame == "panda_hand_tcp"
    assert panda.locked_joints == {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}
    assert panda.start == (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785)
    assert (ur5.tool_frame, ur5.locked_joints, ur5.start) == (
        "tool0",
        {},
        (0.0, -1.2, 1.6, -1.97, -1.57, 0.0),
    )
    assert (xarm7.tool_frame, xarm7.start) == ("link_eef", (0.0, -0.3, 0.0, 0.8, 0.0, 1.1, 0.0))
    assert all(resolve(name).package_dirs for name in preset_names()[1:])


def test_a_named_arms_tool_and_axes_are_defaults_the_user_overrides(tmp_path):
    robot = _load("kinova", tool_frame="j2s6s200_link_6", axes="xz")
    assert (robot.tool_frame, robot.axes, robot.n) == ("j2s6s200_link_6", "xz", 6)
    scenario = tmp_path / "talos.toml"
    scenario.write_text('[robot]\nname = "talos_left_arm"\naxes = "xz"\n')
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # its wrist's friction is a third of its effort limit
        robot = load_scenario(scenario).robot()  # prepared once: posture and path chosen
    assert (robot.name, robot.tool_frame, robot.axes) == ("talos_left_arm", "gripper_left_base_link", "xz")  # fmt: skip


def test_a_sweep_takes_the_names_of_the_collection():
    spec = spec_from_tables({}, {"robot.name": ["kinova", "so101", "double_pendulum"]})
    assert [case.table["robot"]["name"] for case in spec.cases] == ["kinova", "so101", "double_pendulum"]  # fmt: skip
    with pytest.raises(ConfigurationError, match=r"robot 'kinovaa' is neither a name nnac knows"):
        spec_from_tables({}, {"robot.name": ["kinova", "kinovaa"]})


def _listed(capsys) -> dict[str, list[str]]:
    """``nnac info --list``'s rows by name (columns: name, n, reach, tool, axes, notes…)."""
    assert main(["info", "--list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split() == ["name", "n", "reach", "[m]", "tool", "frame", "axes"]
    assert lines[-1].startswith("presets (start posture and path picked by hand): planar3r, panda")
    return {line.split()[0]: line.split() for line in lines[1:-1]}


def test_info_list_names_every_arm_with_its_joints_reach_tool_and_axes(capsys, no_posture_chosen):
    rows = _listed(capsys)
    assert list(rows) == robot_names()
    for name, row in rows.items():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            robot = load_robot(name)
        assert row[1:5] == [str(robot.n), f"{reach(robot)[1]:.2f}", robot.tool_frame, robot.axes]
    assert rows["kinova"][:5] == ["kinova", "6", "1.10", "j2s6s200_end_effector", "xyz"]
    assert rows["double_pendulum"][:5] == ["double_pendulum", "2", "0.30", "link3", "yz"]
    assert (
        " ".join(rows["pr2_right_arm"][5:]) == "1 URDF warning (nnac info pr2_right_arm shows it)"
    )


def test_info_list_shows_an_arm_that_does_not_load_with_its_reason(capsys, monkeypatch, tmp_path):
    monkeypatch.setattr(catalog, "example_robot_data_dir", lambda: tmp_path)  # files gone
    rows = _listed(capsys)
    assert rows["planar3r"][1:5] == ["3", "1.20", "tool", "xz"]
    assert " ".join(rows["kinova"][1:]) == (
        "- - j2s6s200_end_effector xyz does not load: no such URDF file"
    )

    def not_installed():
        raise NnacError("the example-robot-data package is not installed (pip install …)")

    monkeypatch.setattr(catalog, "example_robot_data_dir", not_installed)
    rows = _listed(capsys)
    assert " ".join(rows["ur3"][1:]) == (
        "- - ? ? does not load: the example-robot-data package is not installed (pip install …)"
    )


def test_info_list_refuses_a_robot_name_in_one_line(capsys):
    assert main(["info", "--list", "kinova"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err == (
        "nnac: error: --list: lists every arm: give it without the robot 'kinova' "
        "(nnac info NAME describes one arm)\n"
    )
    assert main(["info", "--list", "--tool", "tool0"]) == 2
    assert "give it without --tool " in capsys.readouterr().err


def test_an_unknown_name_lists_the_known_ones_sorted_and_points_at_the_list(capsys):
    with pytest.raises(UnknownRobotError) as error:
        Robot.load("kinovaa")
    assert error.value.available == sorted(robot_names())
    known = ", ".join(sorted(robot_names()))
    assert str(error.value) == (
        f"unknown robot 'kinovaa'; known robots: {known} (nnac info --list describes each), or "
        "give the path of a URDF file"
    )
    assert re.search(
        r"known robots: a1_leg, allegro_index, .*, ur5, xarm7, z1 \(", str(error.value)
    )
    assert main(["info", "kinovaa"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("nnac: error: unknown robot 'kinovaa'")


def test_info_without_a_robot_still_describes_planar3r(capsys):
    assert main(["info"]) == 0
    assert capsys.readouterr().out.startswith("planar3r: ")


def test_a_source_checkout_finds_the_shipped_urdfs_beside_the_package(monkeypatch):
    """Imported from the repository (no installed ``nnac._robots``), the shipped URDFs are the
    repository's robots/ folder, wherever the catalog module sits inside the package."""

    def not_installed(name):
        raise ModuleNotFoundError(name)

    monkeypatch.setattr(catalog.resources, "files", not_installed)
    folder = catalog.shipped_robots_dir()
    assert folder == Path(__file__).resolve().parent.parent / "robots"
    assert (folder / "planar3r.urdf").is_file()
