"""The Meshcat viewer, checked in a real (headless) browser, and the run's independence from it."""

from __future__ import annotations

import math
import os
import socket
import warnings
from dataclasses import replace

import numpy as np
import pytest
from conftest import load_robot

from nnac.exceptions import NnacWarning, ViewerStoppedError
from nnac.setup.presets import scenario_for
from nnac.setup.scenario import default_scenario
from nnac.sim.log import SimulationLog
from nnac.sim.observer import Observer
from nnac.viewer.screenshot import chromium, free_port, read_png, screenshot

pytestmark = pytest.mark.skipif(
    chromium() is None and not os.environ.get("CI"),
    reason="Chromium is not installed (apt-get install chromium); CI installs it",
)


def changed(a: np.ndarray, b: np.ndarray, threshold: int = 40) -> np.ndarray:
    """Pixels that differ visibly between two screenshots."""
    return np.abs(a.astype(int) - b.astype(int)).max(axis=2) > threshold


@pytest.mark.parametrize("name", ["planar3r", "panda"])
def test_the_viewer_draws_the_arm_and_follows_the_simulation(name, tmp_path):
    from nnac.viewer.meshcat_viewer import Viewer

    robot = load_robot(name)
    meshes = robot.visual_geometry().ngeoms
    port = free_port()
    with Viewer(robot, port=port) as viewer:
        assert viewer.url == f"http://127.0.0.1:{port}/static/"
        viewer.meshcat["nnac/robot"].set_property("visible", False)
        empty = read_png(screenshot(viewer.url, tmp_path / "empty.png", min_meshes=meshes))
        viewer.meshcat["nnac/robot"].set_property("visible", True)
        viewer.show(robot.start_posture)
        before = read_png(screenshot(viewer.url, tmp_path / "before.png", min_meshes=meshes))
        arm = changed(before, empty)
        assert arm.sum() > 500, "the arm is not drawn"
        # advance the simulation with the viewer attached, at its fastest
        scenario = replace(scenario_for(name), duration=1.5)
        log = scenario.run(observer=viewer.observer(math.inf))
        moved = float(np.abs(log.q[-1] - log.q[0]).max())
        assert moved > 0.05
        # only the arm: the tool's trace alone would change the picture
        for name in ("trace", "desired", "indicators"):
            viewer.meshcat[f"nnac/{name}"].set_property("visible", False)
        after = read_png(screenshot(viewer.url, tmp_path / "after.png", min_meshes=meshes))
    difference = changed(after, before)
    rows, cols = np.nonzero(arm)
    box = difference[rows.min() : rows.max() + 1, cols.min() : cols.max() + 1]
    assert box.sum() > 100, "the picture did not change where the arm is"


def test_exported_html_plays_offline(tmp_path):
    from nnac.viewer.meshcat_viewer import Viewer

    robot = load_robot("planar3r")
    log = replace(default_scenario(), duration=2.0).run()
    with Viewer(robot) as viewer:
        viewer.meshcat["nnac/robot"].set_property("visible", False)
        empty = read_png(screenshot(viewer.url, tmp_path / "empty.png", min_meshes=8))
        viewer.meshcat["nnac/robot"].set_property("visible", True)
        page = viewer.export_html(log, tmp_path / "run.html")
    # the server is closed: the page must stand alone
    text = page.read_text()
    assert "http://" not in text.split("<script>")[0] and "MeshCat.Viewer" in text
    shot = read_png(screenshot(page.as_uri(), tmp_path / "page.png", min_meshes=8))
    assert changed(shot, empty).sum() > 500


def test_the_readmes_export_command_writes_the_page_outside_the_results_folder(
    tmp_path, monkeypatch, capsys
):
    from nnac.app.cli import main

    monkeypatch.chdir(tmp_path)  # `nnac run --duration 0.5 --export-html run.html`, as printed
    code = main(
        ["run", "--duration", "0.5", "--export-html", "run.html", "--out", "out", "--quiet"]
    )
    assert code == 0, capsys.readouterr().err
    assert (tmp_path / "run.html").stat().st_size > 1000
    assert "run.html)" in capsys.readouterr().out


def test_a_port_in_use_is_a_clear_error():
    from nnac.viewer.meshcat_viewer import Viewer, ViewerError

    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        with pytest.raises(
            ViewerError,
            match=rf"the Meshcat server cannot start: cannot listen on 127\.0\.0\.1:{port}",
        ):
            Viewer(load_robot("planar3r"), port=port)


def listening_addresses(port: int) -> set[str]:
    """The local addresses of every socket listening on ``port``, from the kernel's tables."""
    addresses = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        with open(table) as rows:
            next(rows)
            for row in rows:
                local, state = row.split()[1], row.split()[3]
                address, hex_port = local.split(":")
                if state != "0A" or int(hex_port, 16) != port:  # 0A: LISTEN
                    continue
                raw = bytes.fromhex(address)
                # the kernel prints each 32-bit word in host (little-endian) order
                words = b"".join(raw[i : i + 4][::-1] for i in range(0, len(raw), 4))
                addresses.add(
                    socket.inet_ntop(socket.AF_INET if len(raw) == 4 else socket.AF_INET6, words)
                )
    return addresses


@pytest.mark.skipif(not os.path.exists("/proc/net/tcp"), reason="reads Linux's socket tables")
def test_the_viewer_listens_on_loopback_only():
    from nnac.viewer.meshcat_viewer import Viewer

    port = free_port()
    with Viewer(load_robot("planar3r"), port=port):
        assert listening_addresses(port) == {"127.0.0.1"}
    assert listening_addresses(port) == set()


def test_a_log_of_another_robot_is_refused(tmp_path):
    from nnac.viewer.meshcat_viewer import Viewer, ViewerError

    log = replace(default_scenario(), duration=0.1).run()
    with (
        Viewer(load_robot("panda")) as viewer,
        pytest.raises(
            ViewerError,
            match=r"the log is of robot 'planar3r' with joints \['joint1', 'joint2', 'joint3'\], not of 'panda'",
        ),
    ):
        viewer.play(log)


def test_replay_from_a_saved_log_through_the_cli(tmp_path):
    from nnac.app.cli import main

    log = replace(default_scenario(), duration=0.5).run()
    log.save(tmp_path / "log")
    page = tmp_path / "replay.html"
    assert (
        main(["replay", str(tmp_path / "log.npz"), "--speed", "inf", "--export-html", str(page)])
        == 0
    )
    assert page.stat().st_size > 100_000


def test_a_failing_viewer_never_loses_the_run():
    def broken(t, q, values):
        raise ConnectionError("the viewer went away")

    scenario = replace(default_scenario(), duration=0.5)
    with pytest.warns(
        NnacWarning, match=r"the viewer failed and is left out: the viewer went away"
    ):
        log = scenario.run(observer=Observer(broken))
    assert log.status == "complete" and log.t[-1] == pytest.approx(0.5)
    with pytest.raises(
        ViewerStoppedError, match=r"the run stopped at t = 0\.000 s because the viewer failed"
    ) as info:
        scenario.run(observer=Observer(broken, errors="stop"))
    assert isinstance(info.value.log, SimulationLog) and info.value.log.status == "interrupted"


def test_cli_runs_on_without_a_viewer_that_cannot_start(tmp_path, capsys):
    from nnac.app.cli import main

    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = str(taken.getsockname()[1])
        args = ["run", "--viewer", "--port", port, "--duration", "0.3", "--no-figures", "--quiet"]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            assert main([*args, "--out", str(tmp_path / "a")]) == 0
        assert "running without the viewer" in capsys.readouterr().err
        assert (tmp_path / "a" / "log.npz").is_file()
        assert main([*args, "--viewer-errors", "stop", "--out", str(tmp_path / "b")]) == 2
        assert "the Meshcat server cannot start" in capsys.readouterr().err


def test_meshcat_absent_is_a_clear_error(monkeypatch):
    import sys

    from nnac.viewer.meshcat_viewer import Viewer, ViewerError

    monkeypatch.setitem(sys.modules, "meshcat", None)  # import meshcat now fails
    with pytest.raises(ViewerError, match=r"the viewer needs meshcat"):
        Viewer(load_robot("planar3r"))


def test_a_pose_task_shows_the_tool_and_desired_frames(tmp_path):
    """The triads are drawn where the tool and the desired pose are (rebuilt from the log alone)."""
    import pinocchio as pin

    from nnac import Robot
    from nnac.viewer.meshcat_viewer import Viewer

    robot = Robot.load("ur5", orientation="full")
    start = robot.position(robot.start_posture)[3:]
    goal = pin.log3(pin.exp3(np.array([0.0, 0.4, 0.0])) @ pin.exp3(start))
    from nnac.setup.overrides import apply_overrides

    scenario = apply_overrides(
        replace(scenario_for("ur5"), task_kind="pose", duration=1.0),
        {"trajectory": {"orientation_goal": goal.tolist(), "orientation_duration": 0.8}},
    )
    prepared = scenario.prepare()
    log = prepared.run()
    desired = prepared.trajectory.sample(log.t)
    meshes = robot.visual_geometry().ngeoms
    with Viewer(robot) as viewer:
        assert viewer.pose
        for k in (0, 400, log.t.size - 1):  # the desired pose from the log is the trajectory's
            pose = viewer.logged_pose(log, k)
            np.testing.assert_allclose(pose[:3, 3], desired.position[k, :3], atol=1e-12)
            np.testing.assert_allclose(pose[:3, :3], pin.exp3(desired.position[k, 3:]), atol=1e-9)
        viewer.show_desired_path(prepared.trajectory, prepared.q0, 1.0)
        live = viewer.desired_pose(0.5)
        np.testing.assert_allclose(live[:3, :3], pin.exp3(prepared.trajectory.at(0.5).position[3:]),
                                   atol=1e-12)  # fmt: skip
        viewer.play(log, speed=math.inf)
        for name in ("robot", "trace", "desired", "indicators"):
            viewer.meshcat[f"nnac/{name}"].set_property("visible", False)
        viewer.meshcat["nnac/frames"].set_property("visible", False)
        empty = read_png(screenshot(viewer.url, tmp_path / "empty.png", min_meshes=meshes))
        viewer.meshcat["nnac/frames"].set_property("visible", True)
        shots = {}
        for shown, hidden in (("tool", "desired"), ("desired", "tool")):
            viewer.meshcat[f"nnac/frames/{shown}"].set_property("visible", True)
            viewer.meshcat[f"nnac/frames/{hidden}"].set_property("visible", False)
            shots[shown] = read_png(screenshot(viewer.url, tmp_path / f"{shown}.png",
                                               min_meshes=meshes))  # fmt: skip
    for name, shot in shots.items():
        assert changed(shot, empty).sum() > 50, f"the {name} frame's triad is not drawn"
