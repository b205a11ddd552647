"""With obstacles, the log holds the arm's clearance per row and the summary its minimum: checked
against coal's own distances on the URDF's collision geometry, through save/load and the command
line; without obstacles neither appears."""

from __future__ import annotations

import json
from dataclasses import replace

import coal
import numpy as np
import pinocchio as pin
import pytest
from conftest import load_robot

from nnac import scenario_for
from nnac.app.cli import main
from nnac.model.meshes import absolute_mesh_paths
from nnac.model.obstacles import Obstacle
from nnac.sim.log import SimulationLog

SPHERE = Obstacle("sphere", (0.45, 0.0, 0.35), radius=0.05)


def _independent_clearance(robot, obstacle: Obstacle, qs: np.ndarray) -> np.ndarray:
    """Least distance [m] between the Panda's moving collision shapes (its URDF's, read by
    Pinocchio) and a sphere, by pin.computeDistances (coal), per posture."""
    xml = absolute_mesh_paths(robot.description, robot.package_dirs)
    model = pin.buildModelFromXML(xml)
    geometry = pin.buildGeomFromUrdfString(model, xml, pin.GeometryType.COLLISION)
    placement = pin.SE3(np.eye(3), np.array(obstacle.center))
    sphere = geometry.addGeometryObject(
        pin.GeometryObject("sphere", 0, placement, coal.Sphere(obstacle.radius))
    )
    for index, shape in enumerate(geometry.geometryObjects[:-1]):
        if shape.parentJoint > 0:
            geometry.addCollisionPair(pin.CollisionPair(index, sphere))
    data, geometry_data = model.createData(), pin.GeometryData(geometry)
    out = []
    for q in qs:
        full = pin.neutral(model)
        full[: q.size] = q  # the Panda's fingers are the last joints, locked at neutral
        pin.computeDistances(model, data, geometry, geometry_data, full)
        out.append(min(result.min_distance for result in geometry_data.distanceResults))
    return np.array(out)


@pytest.fixture(scope="module")
def run():
    scenario = replace(scenario_for("panda"), duration=0.3, obstacles=(SPHERE,))
    return scenario.run()


def test_the_log_has_the_clearance_that_coal_measures(run):
    robot = load_robot("panda")
    rows = np.linspace(0, len(run.q) - 1, 7).astype(int)
    expected = _independent_clearance(robot, SPHERE, run.q[rows])
    assert run.clearance.shape == (len(run.q),)
    np.testing.assert_allclose(run.clearance[rows], expected, atol=1e-6)
    assert 0.0 < run.clearance.min() < 0.2  # the sphere is near the arm, not touching it
    assert run.summary()["min_clearance_m"] == pytest.approx(run.clearance.min(), abs=0)


def test_the_clearance_survives_save_and_load(run, tmp_path):
    run.save(tmp_path / "log")
    again = SimulationLog.load(tmp_path / "log")
    np.testing.assert_array_equal(again.clearance, run.clearance)
    saved = json.loads((tmp_path / "log.json").read_text())
    assert saved["summary"]["min_clearance_m"] == pytest.approx(run.clearance.min(), abs=0)


def test_a_run_without_obstacles_has_no_clearance(tmp_path):
    log = replace(scenario_for("panda"), duration=0.1).run()
    assert log.clearance is None and "min_clearance_m" not in log.summary()


def test_the_command_lines_obstacle_reaches_the_log(tmp_path, capsys):
    out = tmp_path / "out"
    argv = ["run", "--robot", "panda", "--obstacle", "sphere:0.45,0,0.35,0.05", "--duration",
            "0.2", "--no-figures", "--quiet", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0, capsys.readouterr().err
    with np.load(out / "log.npz") as arrays:
        clearance = arrays["clearance"]
    summary = json.loads((out / "log.json").read_text())["summary"]
    assert summary["min_clearance_m"] == pytest.approx(clearance.min(), abs=0)
    assert clearance.size == summary["steps"] + 1


def test_the_example_scene_keeps_the_arm_clear_of_its_sphere():
    """examples/obstacle_panda.toml: the sphere is one the default strategy-2 run passes through,
    and the clearance criterion keeps the arm off it (the README's figures are of 20 s runs)."""
    from pathlib import Path

    from nnac.setup.scenario_file import load_scenario

    path = Path(__file__).resolve().parent.parent / "examples" / "obstacle_panda.toml"
    scenario = replace(load_scenario(path), duration=3.0)
    kept = scenario.run()
    plain = replace(scenario, strategy={"kind": "augmented", "criterion": "rest_posture"}).run()
    assert kept.status == "complete"
    assert plain.clearance.min() < 0.0 < 0.02 <= kept.clearance.min()
