"""An exported page: built with no server, small, animated at 30 frames per simulated second, and
showing the arm moving in headless Chromium."""

from __future__ import annotations

import os
import re
from pathlib import Path

import meshcat
import numpy as np
import pinocchio as pin
import pytest
from conftest import load_robot, random_arm

from nnac.sim.log import SimulationLog
from nnac.viewer.compact_mesh import compact_mesh
from nnac.viewer.page import export_page, page_commands, run_page
from nnac.viewer.screenshot import at_time, chromium, read_png, screenshot

VIEWER_SCRIPT = (Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js").read_text()
#: The issue's bound on a 20 s run's page.
PAGE_LIMIT = 2_000_000  # [bytes]
HIDE_ARM = "viewer.scene_tree.find(['meshcat','nnac','robot']).object.visible = false; 1"
needs_chromium = pytest.mark.skipif(
    chromium() is None and not os.environ.get("CI"),
    reason="Chromium is not installed (apt-get install chromium); CI installs it",
)


def swinging_log(robot, duration: float = 20.0, dt: float = 0.001) -> SimulationLog:
    """A log of ``robot`` over ``duration`` [s] at 1/dt Hz, every joint swinging by 0.4 rad about
    the start posture with a period of 5 s (phases apart), as a run would record it."""
    t = np.arange(0.0, duration + dt / 2, dt)
    phases = np.arange(robot.n)
    q = robot.start_posture + 0.4 * np.sin(2 * np.pi * t[:, None] / 5.0 + phases)
    x = np.array([robot.tool_position(row) for row in q])[:, : robot.m]
    zeros = np.zeros_like(q)
    metadata = {"robot": robot.name, "joint_names": list(robot.joint_names)}
    return SimulationLog(t=t, q=q, qd=zeros, x=x, xd=x.copy(), tau=zeros,
                         saturated=np.zeros(t.size, bool), metadata=metadata)  # fmt: skip


ARMS = {
    "planar3r": lambda: load_robot("planar3r"),
    "panda": lambda: load_robot("panda"),
    "ur5": lambda: load_robot("ur5"),
    "random arm": lambda: random_arm(7, 5),
}


@pytest.mark.parametrize("name", list(ARMS))
def test_a_20s_page_is_small_needs_no_server_and_animates_each_30th_of_a_second(name):
    robot = ARMS[name]()
    log = swinging_log(robot)
    text = run_page(robot, log)
    assert len(text.encode("utf-8")) < PAGE_LIMIT
    assert "127.0.0.1" not in text
    ours = text.replace(VIEWER_SCRIPT, "")  # the page around meshcat's own script
    assert len(ours) < len(text) and not re.search(r"src=|href=|https?://|ws://|fetch\(", ours)
    commands = page_commands(text)
    assert commands[-1]["type"] == "set_animation"  # last: every node it moves exists by then
    clips = {a["path"]: a["clip"] for a in commands[-1]["animations"]}
    data = robot.model.createData()
    for joint in range(1, robot.model.njoints):
        clip = clips.get(f"/meshcat/nnac/robot/joint{joint}")
        if clip is None:
            continue  # a joint that carries no geometry is not drawn
        tracks = {track["name"]: track["keys"] for track in clip["tracks"]}
        times = np.array([key["time"] for key in tracks[".position"]]) / clip["fps"]
        # about 30 frames a simulated second, evenly spaced, each at a logged instant, from 0 to
        # the run's last row (the final interval shorter)
        spacing = np.diff(times)
        assert spacing[:-1].min() > 1 / 31 and spacing[:-1].max() < 1 / 29
        np.testing.assert_allclose(spacing[:-1], spacing[0], atol=1e-6)
        assert 0 < spacing[-1] <= spacing[0] + 1e-6
        assert times[0] == 0 and times[-1] == pytest.approx(log.t[-1], abs=1e-6)
        for i in (0, 1, times.size // 3, times.size - 1):  # the joint's placement at that instant
            row = int(np.argmin(np.abs(log.t - times[i])))
            assert abs(log.t[row] - times[i]) < 1e-6
            pin.forwardKinematics(robot.model, data, log.q[row])
            placement = data.oMi[joint]
            np.testing.assert_allclose(tracks[".position"][i]["value"], placement.translation,
                                       atol=1e-6)  # fmt: skip
            x, y, z, w = tracks[".quaternion"][i]["value"]
            rotation = pin.Quaternion(w, x, y, z).toRotationMatrix()
            np.testing.assert_allclose(rotation, placement.rotation, atol=1e-5)


def sphere(radius: float, rings: int = 120) -> tuple[np.ndarray, np.ndarray]:
    """A finely tessellated UV sphere: vertices (V, 3), outward-wound triangles (T, 3)."""
    theta = np.linspace(0, np.pi, rings + 1)[1:-1]
    phi = np.linspace(0, 2 * np.pi, 2 * rings, endpoint=False)
    grid = np.stack([np.outer(np.sin(theta), np.cos(phi)), np.outer(np.sin(theta), np.sin(phi)),
                     np.outer(np.cos(theta), np.ones_like(phi))], axis=-1).reshape(-1, 3)  # fmt: skip
    vertices = radius * np.vstack([[0, 0, 1], grid, [0, 0, -1]])
    index = lambda i, j: 1 + i * phi.size + j % phi.size  # noqa: E731
    faces = [(0, index(0, j), index(0, j + 1)) for j in range(phi.size)]
    for i in range(theta.size - 1):
        for j in range(phi.size):
            faces += [(index(i, j), index(i + 1, j), index(i + 1, j + 1)),
                      (index(i, j), index(i + 1, j + 1), index(i, j + 1))]  # fmt: skip
    last = len(vertices) - 1
    faces += [
        (last, index(theta.size - 1, j + 1), index(theta.size - 1, j)) for j in range(phi.size)
    ]
    return vertices, np.array(faces)


def test_a_compacted_mesh_is_the_same_surface_to_within_a_cell():
    radius, cell = 0.1, 0.01
    vertices, faces = sphere(radius)
    small, triangles = compact_mesh(vertices, faces, cell)
    assert len(small) < len(vertices) / 10 and small.dtype == np.float32
    distance = np.abs(np.linalg.norm(small, axis=1) - radius)
    assert distance.max() < cell  # a cluster's mean lies inside the cell, near the surface
    corners = small[triangles]
    normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    outward = np.einsum("ij,ij->i", normals, corners.mean(axis=1)) > 0
    assert outward.mean() > 0.95  # the winding, so the outward normals, survive
    assert len(np.unique(np.sort(triangles, axis=1), axis=0)) == len(triangles)
    inside = vertices * 1e-3 + cell / 2  # within one cell: every triangle collapses
    _, kept = compact_mesh(inside, faces, cell)
    assert len(kept) == len(faces), "a part smaller than a cell must not disappear"


def arm_pixels(page, tmp_path, seconds: float, meshes: int) -> tuple[np.ndarray, np.ndarray]:
    """Screenshots of ``page`` stopped at ``seconds``, with the arm and with it hidden."""
    shot = read_png(screenshot(page.as_uri(), tmp_path / f"at{seconds:g}.png", min_meshes=meshes,
                               then=at_time(seconds)))  # fmt: skip
    hidden = read_png(screenshot(page.as_uri(), tmp_path / f"bare{seconds:g}.png",
                                 min_meshes=meshes, then=at_time(seconds) + ";" + HIDE_ARM))  # fmt: skip
    return shot, hidden


def changed(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.abs(a.astype(int) - b.astype(int)).max(axis=2) > 40


@needs_chromium
@pytest.mark.parametrize("name", ["planar3r", "panda"])
def test_the_page_shows_the_arm_moving_and_in_the_middle(name, tmp_path):
    robot = ARMS[name]()
    log = swinging_log(robot, duration=5.0)
    page = export_page(robot, log, tmp_path / "run.html")
    meshes = robot.visual_geometry().ngeoms
    # the two instants the tool is farthest apart, from the log alone
    tool = np.array([robot.tool_position(q) for q in log.q[::33]])
    apart = np.linalg.norm(tool[:, None] - tool[None], axis=2)
    first, second = np.unravel_index(np.argmax(apart), apart.shape)
    times = log.t[::33][[first, second]]
    (a, bare_a), (b, bare_b) = (arm_pixels(page, tmp_path, t, meshes) for t in times)
    arm_a, arm_b = changed(a, bare_a), changed(b, bare_b)
    assert arm_a.sum() > 500 and arm_b.sum() > 500, "the arm is not drawn"
    assert (arm_a ^ arm_b).sum() > 0.2 * min(arm_a.sum(), arm_b.sum()), "the arm did not move"
    for arm in (arm_a, arm_b):  # the camera looks at the arm, not at its base
        rows, cols = np.nonzero(arm)
        height, width = arm.shape
        assert abs((rows.min() + rows.max()) / 2 - height / 2) < 0.12 * height
        assert abs((cols.min() + cols.max()) / 2 - width / 2) < 0.12 * width
        assert rows.min() > 0 and rows.max() < height - 1, "the arm runs off the picture"


def test_replay_and_run_export_a_page_without_starting_a_server(tmp_path, monkeypatch, capsys):
    from nnac.app.cli import main
    from nnac.viewer import meshcat_process

    def no_server(*args, **kwargs):
        raise AssertionError("a Meshcat server was started for a page")

    monkeypatch.setattr(meshcat_process.MeshcatServer, "__init__", no_server)
    out = tmp_path / "out"
    code = main(["run", "--duration", "0.5", "--no-figures", "--quiet", "--out", str(out),
                 "--export-html", str(tmp_path / "run.html")])  # fmt: skip
    assert code == 0, capsys.readouterr().err
    # a replay that played the run first would need the server
    code = main(["replay", str(out / "log.npz"), "--export-html", str(tmp_path / "replay.html")])
    assert code == 0, capsys.readouterr().err
    for name in ("run.html", "replay.html"):
        commands = page_commands((tmp_path / name).read_text(encoding="utf-8"))
        assert commands[-1]["type"] == "set_animation"


def doc_block(language: str, needle: str) -> str:
    """The ```language block of docs/viewer.md that holds ``needle``."""
    text = (Path(__file__).resolve().parent.parent / "docs" / "viewer.md").read_text(
        encoding="utf-8"
    )
    (block,) = [b for b in re.findall(rf"```{language}\n(.*?)```", text, flags=re.S) if needle in b]
    return block


def bare_page(robot, log, path: Path) -> Path:
    """The page of ``log`` with the arm left out (what a screenshot with no arm shows)."""
    from nnac.viewer.page import animate, recorded_scene

    scene, window = recorded_scene(robot)
    animate(scene, log)
    scene.meshcat["nnac/robot"].delete()
    path.write_text(window.page("bare"), encoding="utf-8")
    return path


@needs_chromium
def test_the_docs_screenshot_recipes_work_as_printed(tmp_path, monkeypatch):
    import shlex
    import subprocess
    import sys

    robot = load_robot("planar3r")
    log = swinging_log(robot, duration=3.0)
    log.metadata["scenario"] = {"robot": "planar3r"}  # what a replay loads the arm from
    log.save(tmp_path / "results" / "log")
    shell = doc_block("bash", "chromium --headless").replace("results/…/log.npz", "results/log.npz")
    ours = shlex.join(
        [sys.executable, "-c", "import sys; from nnac.app.cli import main; sys.exit(main())"]
    )
    commands = [line.replace("nnac ", ours + " ", 1) if line.startswith("nnac ") else line
                for line in shell.replace("\\\n", " ").splitlines() if line.strip()]  # fmt: skip
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parent.parent)}
    for command in commands:
        subprocess.run(command, shell=True, cwd=tmp_path, env=env, check=True, timeout=300,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    bare_page(robot, log, tmp_path / "bare.html")
    bare_command = commands[-1].replace("run.png", "bare.png").replace("run.html", "bare.html")
    subprocess.run(bare_command, shell=True, cwd=tmp_path, check=True, timeout=300,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    shot, bare = read_png(tmp_path / "run.png"), read_png(tmp_path / "bare.png")
    assert changed(shot, bare).sum() > 500, "the shell recipe's picture has no arm"
    monkeypatch.chdir(tmp_path)  # the Python recipe, in the same folder
    exec(doc_block("python", "at_time(2.5)"), {})
    # min_meshes=1: a page applies its whole scene at once, once inflated
    bare = read_png(screenshot((tmp_path / "bare.html").as_uri(), tmp_path / "bare2.png"))
    assert changed(read_png(tmp_path / "run.png"), bare).sum() > 500


def test_a_live_run_still_exports_its_page(tmp_path, capsys):
    from nnac.app.cli import main

    page = tmp_path / "run.html"
    code = main(["run", "--viewer", "--speed", "inf", "--duration", "0.3", "--no-figures",
                 "--quiet", "--out", str(tmp_path / "out"), "--export-html", str(page)])  # fmt: skip
    assert code == 0, capsys.readouterr().err
    commands = page_commands(page.read_text(encoding="utf-8"))
    keys = commands[-1]["animations"][0]["clip"]["tracks"][0]["keys"]
    assert len(keys) == len(range(0, 301, 33)) + 1  # rows 0, 33, …, 297 and 300 (the end)


def test_a_strategy_2_page_animates_its_bars():
    robot = load_robot("panda")
    log = swinging_log(robot, duration=2.0)
    h = np.sin(log.t)[:, None] * [0.01, 0.02, 0.0, 0.03]  # made-up h (N, 4) and Ω (N,)
    log.task_values = {"h": h, "criterion": 0.5 + 0.4 * np.cos(log.t)}
    log.omega = log.task_values["criterion"]
    commands = page_commands(run_page(robot, log))
    clips = {a["path"]: a["clip"] for a in commands[-1]["animations"]}
    for name, expected in (("h", 20.0 * np.linalg.norm(h, axis=1)), ("omega", log.omega)):
        tracks = {t["name"]: t["keys"] for t in clips[f"/meshcat/nnac/indicators/{name}"]["tracks"]}
        for key in tracks[".scale"][::7]:
            row = int(
                np.argmin(
                    np.abs(log.t - key["time"] / clips[f"/meshcat/nnac/indicators/{name}"]["fps"])
                )
            )
            height = min(max(expected[row], 1e-3), 2.0)  # a bar stays within 1 mm – 2 m
            assert key["value"][2] == pytest.approx(height, rel=1e-6)
        assert all(k["value"][2] == pytest.approx(2 * p["value"][2], rel=1e-6)
                   for k, p in zip(tracks[".scale"], tracks[".position"]))  # fmt: skip
