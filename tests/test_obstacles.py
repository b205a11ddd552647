"""Obstacles through every door: their tables and texts, scenario files and their round trip through a
run's log, ``--obstacle`` on the real command line, sweeps, and the viewer's scene and picture."""

from __future__ import annotations

import base64
import json
import math
import os
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from nnac.app.cli import main
from nnac.exceptions import ConfigurationError
from nnac.model.obstacles import (
    MAX_OBSTACLES,
    Obstacle,
    check_obstacles,
    obstacle_from_table,
    obstacle_from_text,
    obstacles_from_tables,
)
from nnac.setup.scenario import default_scenario
from nnac.setup.scenario_file import load_scenario

SPHERE = {"shape": "sphere", "center": [0.4, 0.6, 0.5], "radius": 0.05}
BOX = {"shape": "box", "center": [0.1, 0.6, 0.1], "size": [0.1, 0.2, 0.3]}
CAPSULE = {"shape": "capsule", "center": [0.2, 0.6, 0.3], "radius": 0.03, "length": 0.2,
           "axis": [2.0, 0.0, 0.0]}  # fmt: skip
#: A scenario file's tables for a short run with one obstacle of each shape.
FILE = """
[simulation]
duration = 0.2

[[obstacles]]
shape = "sphere"
center = [0.4, 0.6, 0.5]
radius = 0.05

[[obstacles]]
shape = "box"
center = [0.1, 0.6, 0.1]
size = [0.1, 0.2, 0.3]

[[obstacles]]
shape = "capsule"
center = [0.2, 0.6, 0.3]
radius = 0.03
length = 0.2
axis = [2.0, 0.0, 0.0]
"""
SPHERE_TEXT = "sphere:0.4,0.6,0.5,0.05"
#: The longest message a refusal may print: a line, with at most ~200 characters of the input.
LONGEST = 260


def one_line(error: Exception) -> str:
    text = str(error)
    assert "\n" not in text and len(text) <= LONGEST, text
    return text


# ---------------------------------------------------------------------- tables and texts


def test_each_shape_from_its_table_and_its_text():
    sphere, box, capsule = (
        obstacle_from_table(t, k) for k, t in enumerate((SPHERE, BOX, CAPSULE), 1)
    )
    assert sphere == Obstacle("sphere", (0.4, 0.6, 0.5), radius=0.05, name="obstacle 1")
    assert box == Obstacle("box", (0.1, 0.6, 0.1), size=(0.1, 0.2, 0.3), name="obstacle 2")
    assert (
        capsule.axis == (1.0, 0.0, 0.0) and capsule.length == 0.2 and capsule.name == "obstacle 3"
    )
    assert obstacle_from_text(SPHERE_TEXT) == sphere
    assert obstacle_from_text("box:0.1,0.6,0.1,0.1,0.2,0.3", 2) == box
    assert obstacle_from_text("capsule:0.2,0.6,0.3,0.03,0.2,2,0,0", 3) == capsule
    assert obstacle_from_text("capsule:0,0,0,0.1,0.5").axis == (0.0, 0.0, 1.0)  # z by default
    # what to_dict writes reads back as the same obstacle
    for k, obstacle in enumerate((sphere, box, capsule), 1):
        assert obstacle_from_table(obstacle.to_dict(), k) == obstacle
        assert json.loads(json.dumps(obstacle.to_dict())) == obstacle.to_dict()


BAD_TABLES = [
    ({"center": [0, 0, 0], "radius": 1}, r"obstacles\[1\]: shape must be one of sphere, box"),
    ({**SPHERE, "shape": "cube"}, r"obstacles\[1\]: shape must be one of .*got 'cube'"),
    ({**SPHERE, "size": [1, 1, 1]}, r"obstacles\[1\]: a sphere takes no key 'size' \(its keys"),
    ({**BOX, "radius": 1}, r"a box takes no key 'radius'"),
    ({"shape": "sphere", "center": [0, 0, 0]}, r"obstacles\[1\]: a sphere needs radius"),
    ({"shape": "capsule", "center": [0, 0, 0]}, r"a capsule needs radius and length"),
    ({**SPHERE, "radius": -0.1}, r"radius must be > 0 m, got -0\.1"),
    ({**SPHERE, "radius": 0}, r"radius must be > 0 m"),
    ({**SPHERE, "radius": "0.1"}, r"radius must be a number \[m\], got '0\.1'"),
    ({**SPHERE, "radius": True}, r"radius must be a number"),
    ({**SPHERE, "radius": math.nan}, r"radius must be finite and within ±1000 m, got nan"),
    ({**SPHERE, "radius": math.inf}, r"radius must be finite"),
    ({**SPHERE, "radius": 10**5000}, r"radius must be finite .*got an integer of \d+ bits"),
    ({**SPHERE, "center": [0, 0]}, r"center must be 3 numbers \[m\], got \[0, 0\]"),
    ({**SPHERE, "center": "abc"}, r"center must be 3 numbers"),
    ({**SPHERE, "center": [0, True, 0]}, r"center must be 3 numbers"),
    ({**SPHERE, "center": [0, 0, 1e4]}, r"center must be finite and within ±1000 m, got 10000"),
    ({**BOX, "size": [0.1, 0.0, 0.1]}, r"size must be 3 numbers > 0 m"),
    ({**CAPSULE, "axis": [0, 0, 0]}, r"axis must not be zero"),
    ({**CAPSULE, "axis": [0, 0, math.nan]}, r"axis must be finite and within ±1000, got nan"),
    ({**SPHERE, "x" * 100_000: 1}, r"a sphere takes no key 'xxx.*\(100000 characters\)"),
    ({**SPHERE, "center": [0.0] * 100_000}, r"center must be 3 numbers .*characters\)$"),
    ("sphere", r"obstacles\[1\]: must be a table with a shape, got 'sphere'"),
]


@pytest.mark.parametrize(("table", "message"), BAD_TABLES)
def test_a_bad_table_is_one_line_naming_it(table, message):
    with pytest.raises(ConfigurationError, match=message) as info:
        obstacle_from_table(table)
    one_line(info.value)


def test_an_array_of_tables_is_counted_from_one_and_bounded():
    assert [o.name for o in obstacles_from_tables([SPHERE, BOX])] == ["obstacle 1", "obstacle 2"]
    with pytest.raises(ConfigurationError, match=r"obstacles\[2\]: a box needs size"):
        obstacles_from_tables([SPHERE, {"shape": "box", "center": [0, 0, 0]}])
    with pytest.raises(ConfigurationError, match=r"\[\[obstacles\]\] table .*not \[obstacles\]"):
        obstacles_from_tables(SPHERE)  # [obstacles], one table
    with pytest.raises(ConfigurationError, match=r"obstacles: must be an array of .*got 3"):
        obstacles_from_tables(3)
    with pytest.raises(ConfigurationError, match=rf"1001 obstacles, more than the {MAX_OBSTACLES}"):
        obstacles_from_tables([SPHERE] * (MAX_OBSTACLES + 1))


BAD_TEXTS = [
    ("sphere:nan,0,0,0.1", r"center must be finite and within ±1000 m, got nan"),
    ("sphere:0,0,0,inf", r"radius must be finite"),
    ("sphere:1e400,0,0,0.1", r"center must be finite .*got inf"),
    ("sphere:0,0,1e6,0.1", r"center must be finite and within ±1000 m, got 1000000\.0"),
    ("sphere:0,0,0,-1", r"radius must be > 0 m"),
    ("sphere:0,0,0", r"a sphere takes sphere:X,Y,Z,R, got 3 numbers"),
    ("box:0,0,0,1,1", r"a box takes box:X,Y,Z,SX,SY,SZ, got 5 numbers"),
    ("capsule:0,0,0,1,1,1", r"a capsule takes capsule:X,Y,Z,R,L\[,AX,AY,AZ\], got 6 numbers"),
    ("capsule:0,0,0,1,1,0,0,0", r"axis must not be zero"),
    ("sphere:0,0,zero,1", r"has a part that is not a number; a sphere takes sphere:X,Y,Z,R"),
    ("sphere:0,0,,1", r"has a part that is not a number"),
    ("cube:0,0,0,1", r"takes sphere:X,Y,Z,R; box:X,Y,Z,SX,SY,SZ; capsule:"),
    ("sphere", r"takes sphere:X,Y,Z,R"),
    ("", r"--obstacle '': takes sphere"),
    ("sphere:" + "1" * 100_000 + ",0,0,1", r"\(100013 characters\): center must be finite"),
    ("sphere:" + "0," * 50_000 + "1", r"a sphere takes sphere:X,Y,Z,R, got 50001 numbers"),
    ("x" * 100_000, r"--obstacle 'x{79}… \(100000 characters\): takes sphere"),
]


@pytest.mark.parametrize(("text", "message"), BAD_TEXTS, ids=lambda v: str(v)[:30])
def test_a_bad_text_is_one_line_naming_it(text, message):
    with pytest.raises(ConfigurationError, match=message) as info:
        obstacle_from_text(text)
    assert one_line(info.value).startswith("--obstacle '")


def test_an_obstacle_built_directly_is_checked_too():
    obstacle = Obstacle("capsule", np.array([0.0, 0.0, 1.0]), radius=1, length=2, axis=[0, 3, 0])
    assert obstacle.center == (0.0, 0.0, 1.0) and obstacle.axis == (0.0, 1.0, 0.0)
    hash(obstacle)  # every field a tuple or a number: usable as a key
    for fields, message in (
        ({"shape": "cube", "center": (0, 0, 0)}, r"obstacle: shape must be one of"),
        ({"shape": "sphere", "center": (0, 0, 0)}, r"obstacle: radius must be > 0 m, got 0\.0"),
        ({"shape": "box", "center": (0, 0, 0), "size": (1, 1, 1), "radius": 2},
         r"a box takes no radius, got 2"),
        ({"shape": "sphere", "center": np.array(1.0), "radius": 1}, r"center must be 3 numbers"),
        ({"shape": "sphere", "center": (0, 0, 0), "radius": 1, "name": ""}, r"name must be"),
    ):  # fmt: skip
        with pytest.raises(ConfigurationError, match=message):
            Obstacle(**fields)
    with pytest.raises(ConfigurationError, match=r"obstacles\[2\]: must be an Obstacle .*'shape'"):
        replace(default_scenario(), obstacles=(obstacle, SPHERE), duration=0.1).prepare()
    assert check_obstacles([obstacle]) == (obstacle,)


# ---------------------------------------------------------------------- scenario files


def test_a_scenario_file_gives_its_obstacles_and_a_runs_log_gives_them_back(tmp_path):
    from nnac.sim.log import SimulationLog
    from nnac.viewer.obstacles import logged_obstacles

    path = tmp_path / "s.toml"
    path.write_text(FILE, encoding="utf-8")
    scenario = load_scenario(path)
    expected = obstacles_from_tables([SPHERE, BOX, CAPSULE])
    assert scenario.obstacles == expected
    assert [o.shape for o in scenario.obstacles] == ["sphere", "box", "capsule"]
    # the scenario's description, as the run's log.json keeps it, reads back to the same obstacles
    assert obstacles_from_tables(scenario.to_dict()["obstacles"]) == expected
    assert "obstacles" not in default_scenario().to_dict()
    scenario.run().save(tmp_path / "run" / "log")
    log = SimulationLog.load(tmp_path / "run" / "log.npz")
    assert logged_obstacles(log.metadata) == expected
    assert logged_obstacles({}) == () and logged_obstacles({"scenario": "?"}) == ()


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('[[obstacles]]\nshape = "cube"\ncenter = [0, 0, 0]\n', r"obstacles\[1\]: shape must be"),
        (FILE + '\n[[obstacles]]\nshape = "sphere"\ncenter = [0, 0, 0]\nradius = 1\ncolour = 3\n',
         r"obstacles\[4\]: a sphere takes no key 'colour'"),
        ('[obstacles]\nshape = "sphere"\n', r"obstacles: write each obstacle as an \[\[obstacles\]\]"),
        ("obstacles = 3\n", r"obstacles: must be an array of \[\[obstacles\]\] tables, got 3"),
        ("[[obstacle]]\n", r"scenario: unknown key 'obstacle'; valid keys: .*obstacles"),
        ("[[obstacles]]\nshape = 'sphere'\ncenter = [0, 0, 0]\nradius = 1" + "0" * 400 + "\n",
         r"obstacles\[1\]: radius must be finite and within ±1000 m, got 1000.*characters\)"),
        ("[[obstacles]]\nshape = 'sphere'\ncenter = [0, 0, 0]\nradius = 1" + "0" * 5000 + "\n",
         r"s\.toml: invalid TOML: Exceeds the limit \(4300 digits\)"),
    ],
    ids=["shape", "key", "one-table", "number", "misspelt", "huge", "huger"],
)  # fmt: skip
def test_a_bad_obstacle_in_a_file_is_one_line_from_the_command(tmp_path, capsys, text, message):
    path = tmp_path / "s.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ConfigurationError, match=message):
        load_scenario(path)
    assert main(["run", "--scenario", str(path), "--out", str(tmp_path / "out")]) == 2
    error = capsys.readouterr().err
    assert re.search(message, error) and error.count("\n") == 1 and len(error) <= LONGEST + 14


# ---------------------------------------------------------------------- the command line


@pytest.mark.parametrize("command", ["run", "compare"])
@pytest.mark.parametrize(("text", "message"), BAD_TEXTS[:3] + BAD_TEXTS[5:6] + BAD_TEXTS[-3:],
                         ids=lambda v: str(v)[:30])  # fmt: skip
def test_a_bad_obstacle_option_is_one_short_line(tmp_path, capsys, command, text, message):
    missing = str(tmp_path / "missing.toml")  # the option is refused before any file is read
    args = ["--scenario", missing, "--obstacle", SPHERE_TEXT, "--obstacle", text]
    assert main([command, *args, "--out", str(tmp_path)]) == 2
    captured = capsys.readouterr()
    assert captured.err.startswith("nnac: error: --obstacle '") and re.search(message, captured.err)
    assert captured.err.count("\n") == 1 and len(captured.err) <= LONGEST + 14
    assert not list(tmp_path.iterdir()), "nothing ran, nothing was written"


def test_the_option_adds_to_the_files_obstacles_and_says_so(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text(FILE, encoding="utf-8")
    args = ["run", "--scenario", str(path), "--obstacle", "box:0,0,1,0.1,0.1,0.1",
            "--obstacle", "sphere:0,0,1.5,0.1", "--no-figures", "--quiet"]  # fmt: skip
    assert main([*args, "--out", str(tmp_path / "out")]) == 0, capsys.readouterr().err
    logged = json.loads((tmp_path / "out" / "log.json").read_text())["metadata"]["scenario"]
    tables = logged["obstacles"]
    assert [t["shape"] for t in tables] == ["sphere", "box", "capsule", "box", "sphere"]
    assert tables[3]["center"] == [0.0, 0.0, 1.0] and tables[4]["radius"] == 0.1
    from nnac.app.arguments import with_obstacles

    names = [o.name for o in with_obstacles(load_scenario(path), ["sphere:0,0,1,1"]).obstacles]
    assert names == ["obstacle 1", "obstacle 2", "obstacle 3", "obstacle 4"]
    for command in ("run", "compare"):
        with pytest.raises(SystemExit):
            main([command, "--help"])
        text = " ".join(capsys.readouterr().out.split())
        assert "--obstacle SHAPE:NUMBERS" in text and "added after a scenario file's" in text
        assert "sphere:X,Y,Z,R, box:X,Y,Z,SX,SY,SZ, capsule:X,Y,Z,R,L[,AX,AY,AZ]" in text


# ---------------------------------------------------------------------- sweeps


def test_a_sweep_takes_obstacles_for_every_case_and_runs(tmp_path):
    from nnac.setup.scenario_file import scenario_from_table
    from nnac.sweep.run import run_sweep
    from nnac.sweep.spec import load_spec

    spec_text = FILE.replace("duration = 0.2", "duration = 0.2\n\n[strategy]\nkind = "
                             '"augmented"\ncriterion = "rest_posture"')  # fmt: skip
    path = tmp_path / "spec.toml"
    path.write_text(spec_text + '\n[sweep]\n"controller.seed" = [0, 1]\n', encoding="utf-8")
    spec = load_spec(path)
    expected = obstacles_from_tables([SPHERE, BOX, CAPSULE])
    for case in spec.cases:
        assert scenario_from_table(case.table).obstacles == expected
    # the obstacles are part of what a case is: another obstacle, another case key
    moved = path.read_text().replace("center = [0.4, 0.6, 0.5]", "center = [0.4, 0.6, 0.6]")
    path.write_text(moved, encoding="utf-8")
    assert {c.key for c in load_spec(path).cases}.isdisjoint(c.key for c in spec.cases)
    result = run_sweep(spec, tmp_path / "out", workers=1, keep_logs=True, progress=False)
    assert result.statuses == {"complete": 2}
    for case in spec.cases:
        document = json.loads((tmp_path / "out" / "cases" / case.key / "log.json").read_text())
        assert obstacles_from_tables(document["metadata"]["scenario"]["obstacles"]) == expected
        assert document["metadata"]["scenario"]["strategy"]["criterion"] == "rest_posture"
    bad = spec_text.replace('shape = "box"', 'shape = "cone"')
    path.write_text(bad + '\n[sweep]\n"controller.seed" = [0, 1]\n', encoding="utf-8")
    with pytest.raises(ConfigurationError, match=r"sweep case 0 .*obstacles\[2\]: shape must"):
        load_spec(path)


# ---------------------------------------------------------------------- the viewer


def scene_commands(page: Path) -> list[dict]:
    """Every Meshcat command a page replays, decoded: an exported page's packed scene, or a live
    server's ``static_html`` (one base64 fetch per command)."""
    import umsgpack

    from nnac.viewer.page import page_commands

    text = page.read_text()
    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", text)
    if not blobs:
        return page_commands(text)
    return [umsgpack.unpackb(base64.b64decode(blob)) for blob in blobs]


def test_a_capsules_cylinder_is_turned_onto_its_axis():
    from nnac.viewer.obstacles import y_onto

    rng = np.random.default_rng(0)
    axes = [np.array(a, dtype=float) for a in ([0, 1, 0], [0, -1, 0], [1, 0, 0], [0, 0, 1])]
    axes += [v / np.linalg.norm(v) for v in rng.normal(size=(20, 3))]
    for axis in axes:
        rotation = y_onto(axis)
        np.testing.assert_allclose(rotation @ [0.0, 1.0, 0.0], axis, atol=1e-12)
        np.testing.assert_allclose(rotation.T @ rotation, np.eye(3), atol=1e-12)
        assert np.linalg.det(rotation) == pytest.approx(1.0)


def test_an_exported_run_holds_its_obstacles_and_a_replay_of_its_folder_too(tmp_path, capsys):
    from nnac.viewer.obstacles import COLOUR, OPACITY

    path = tmp_path / "s.toml"
    path.write_text(FILE, encoding="utf-8")
    page = tmp_path / "run.html"
    args = ["run", "--scenario", str(path), "--export-html", str(page), "--out", str(tmp_path / "out"),
            "--no-figures", "--quiet"]  # fmt: skip
    assert main(args) == 0, capsys.readouterr().err
    replayed = tmp_path / "replay.html"
    log = str(tmp_path / "out" / "log.npz")
    assert main(["replay", log, "--speed", "inf", "--export-html", str(replayed)]) == 0
    for html in (page, replayed):
        commands = scene_commands(html)
        objects = {c["path"]: c["object"] for c in commands if c["type"] == "set_object"}
        moves = {c["path"]: np.reshape(c["matrix"], (4, 4)).T for c in commands
                 if c["type"] == "set_transform"}  # fmt: skip
        root = "/meshcat/nnac/obstacles/"
        shapes = {
            p[len(root) :]: o["geometries"][0] for p, o in objects.items() if p.startswith(root)
        }
        assert shapes.keys() == {"obstacle_1", "obstacle_2", "obstacle_3/cylinder",
                                 "obstacle_3/end_a", "obstacle_3/end_b"}  # fmt: skip
        assert shapes["obstacle_1"]["type"] == "SphereGeometry"
        single = 1e-7  # a page's floats are single precision
        assert shapes["obstacle_1"]["radius"] == pytest.approx(0.05, rel=single)
        assert shapes["obstacle_2"]["type"] == "BoxGeometry"
        assert [shapes["obstacle_2"][k] for k in ("width", "height", "depth")] == pytest.approx(
            [0.1, 0.2, 0.3], rel=single
        )
        assert shapes["obstacle_3/cylinder"]["type"] == "CylinderGeometry"
        assert shapes["obstacle_3/cylinder"]["height"] == pytest.approx(0.2, rel=single)
        for name, thing in objects.items():
            if name.startswith(root):
                material = thing["materials"][0]
                assert material["color"] == COLOUR
                assert material["opacity"] == pytest.approx(OPACITY, rel=single)
                assert material["transparent"] is True
        np.testing.assert_allclose(moves[root + "obstacle_1"][:3, 3], [0.4, 0.6, 0.5], rtol=single)
        capsule = moves[root + "obstacle_3"]
        np.testing.assert_allclose(capsule[:3, 3], [0.2, 0.6, 0.3], rtol=single)
        np.testing.assert_allclose(capsule[:3, 1], [1.0, 0.0, 0.0], atol=single)  # y onto its axis
        np.testing.assert_allclose(
            moves[root + "obstacle_3/end_a"][:3, 3], [0.0, 0.1, 0.0], atol=single
        )


def test_the_live_viewer_of_a_run_shows_its_obstacles(tmp_path, capsys, monkeypatch):
    from nnac.viewer.meshcat_viewer import Viewer

    scenes = []
    close = Viewer.close

    def keep_the_scene(viewer):  # what a browser would be shown, as the run ends
        scenes.append(viewer.meshcat.static_html())
        close(viewer)

    monkeypatch.setattr(Viewer, "close", keep_the_scene)
    args = ["run", "--viewer", "--speed", "inf", "--duration", "0.1", "--obstacle", SPHERE_TEXT,
            "--obstacle", "box:0,0,1,0.1,0.1,0.1", "--no-figures", "--quiet"]  # fmt: skip
    assert main([*args, "--out", str(tmp_path / "out")]) == 0, capsys.readouterr().err
    page = tmp_path / "scene.html"
    page.write_text(scenes[0], encoding="utf-8")
    paths = {c["path"] for c in scene_commands(page) if c["type"] == "set_object"}
    assert {"/meshcat/nnac/obstacles/obstacle_1", "/meshcat/nnac/obstacles/obstacle_2"} <= paths


def test_a_log_with_unusable_obstacles_is_one_line_from_replay(tmp_path, capsys):
    log = replace(default_scenario(), duration=0.1).run()
    log.metadata["scenario"]["obstacles"] = [{"shape": "cone"}]
    log.save(tmp_path / "log")
    code = main(["replay", str(tmp_path / "log.npz"), "--export-html", str(tmp_path / "r.html")])
    assert code == 2
    error = capsys.readouterr().err
    assert "the log's scenario has unusable obstacles: obstacles[1]: shape must be" in error
    assert error.count("\n") == 1


def purple(shot: np.ndarray) -> np.ndarray:
    """Pixels of the obstacles' purple, shaded and seen through: red and blue above green."""
    r, g, b = (shot[..., k].astype(int) for k in range(3))
    return (r - g > 15) & (b - g > 30)


@pytest.mark.skipif(
    __import__("nnac.viewer.screenshot", fromlist=["chromium"]).chromium() is None
    and not os.environ.get("CI"),
    reason="Chromium is not installed (apt-get install chromium); CI installs it",
)
def test_the_obstacles_purple_is_in_the_exported_pages_picture(tmp_path):
    from conftest import load_robot

    from nnac.viewer.meshcat_viewer import Viewer
    from nnac.viewer.screenshot import read_png, screenshot

    robot = load_robot("planar3r")
    bare = replace(default_scenario(), duration=0.3)
    shots = {}
    # in the arm's plane, where the camera looks (SPHERE sits off it): some 1200 pixels
    sphere = obstacles_from_tables([{**SPHERE, "center": [0.4, 0.0, 0.5], "radius": 0.1}])
    for name, obstacles in (("with", sphere), ("without", ())):
        log = replace(bare, obstacles=obstacles).run()
        with Viewer(robot) as viewer:
            page = viewer.export_html(log, tmp_path / f"{name}.html")
        shots[name] = read_png(screenshot(page.as_uri(), tmp_path / f"{name}.png", min_meshes=8))
    assert purple(shots["without"]).sum() < 20, "purple where no obstacle is"
    assert purple(shots["with"]).sum() > 300, "the sphere's purple is not in the picture"
