"""The collision model (nnac.model.collision): distances and witness points against coal's own
``pin.computeDistances`` on the URDF's collision geometry and against geometry computed by hand,
the broad phase against every pair sent to coal, the capsules of an arm without collision
geometry, and the refusal of a start posture inside an obstacle."""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest
from conftest import load_robot

from nnac.exceptions import ConfigurationError, StartCollisionError, UrdfError
from nnac.model.collision import CollisionModel, check_start_clear, clearances, posture_data
from nnac.model.collision_geometry import CAPSULE_SHARE, mesh_hull
from nnac.model.obstacles import Obstacle
from nnac.model.pinocchio_model import build_geometry
from nnac.model.reach import reach

SCENE = (
    Obstacle("sphere", (0.45, 0.15, 0.45), radius=0.08, name="ball"),
    Obstacle("box", (0.35, -0.35, 0.35), size=(0.1, 0.15, 0.3), name="crate"),
    Obstacle("capsule", (0.05, 0.4, 0.5), radius=0.05, length=0.3, axis=(1, 0, 0), name="rod"),
)


def _postures(robot, count: int, seed: int = 7, spread: float = 0.6) -> np.ndarray:
    rng = np.random.default_rng(seed)
    low, high = robot.lower_limits, robot.upper_limits
    return np.clip(robot.start_posture + spread * rng.normal(size=(count, robot.n)), low, high)


def _urdf_distances(robot, obstacles, q) -> dict[tuple[str, str], float]:
    """coal's distances (``pin.computeDistances``) between the URDF's own collision geometry
    (meshes as meshes) and the obstacles, by (geometry name, obstacle name), base left out."""
    geometry = build_geometry(robot.description, robot.package_dirs, robot.locked_joints,
                              pin.GeometryType.COLLISION)  # fmt: skip
    arm = geometry.ngeoms
    for obstacle in obstacles:
        shape = {"sphere": lambda o: coal.Sphere(o.radius), "box": lambda o: coal.Box(*o.size)}
        placement = pin.SE3(np.eye(3), np.array(obstacle.center))
        geometry.addGeometryObject(
            pin.GeometryObject(obstacle.name, 0, 0, placement, shape[obstacle.shape](obstacle))
        )
    for a in range(arm):
        if geometry.geometryObjects[a].parentJoint != 0:
            for o in range(arm, geometry.ngeoms):
                geometry.addCollisionPair(pin.CollisionPair(a, o))
    model = robot.task_kinematics.model
    data, geometry_data = model.createData(), geometry.createData()
    pin.computeDistances(model, data, geometry, geometry_data, q)
    names = [item.name for item in geometry.geometryObjects]
    return {
        (names[pair.first], names[pair.second]): result.min_distance
        for pair, result in zip(geometry.collisionPairs, geometry_data.distanceResults)
    }


def test_distances_match_coal_on_the_urdf_meshes_of_the_panda():
    """The Panda's collision meshes are convex: their hulls give coal's mesh distances."""
    robot = load_robot("panda")
    obstacles = SCENE[:2]
    model = CollisionModel(robot, obstacles)
    collision = model.data()
    names = [item.name for item in model.geometry.geometryObjects]
    for q in _postures(robot, 5):
        expected = _urdf_distances(robot, obstacles, q)
        data = posture_data(robot, q)
        model.place(data, collision)
        got = {}
        for pair in model.obstacle_pairs:
            contact = model.contact(collision, pair)
            got[names[contact.shapes[0]], names[contact.shapes[1]]] = contact.distance
        assert got.keys() == expected.keys()
        positive = [key for key in expected if expected[key] > 1e-3]  # a mesh reads no inside
        assert positive
        for key in positive:
            assert got[key] == pytest.approx(expected[key], abs=1e-8), key
        assert min(got.values()) == pytest.approx(clearances(robot, obstacles, q[None])[0])


def test_witness_points_of_a_finger_box_and_a_sphere_by_hand():
    """Sphere (c, R) against a finger box (placement M, half sides h): d = |c − clamp|(box frame)
    − R; the box's witness is the clamped centre, the sphere's lies on its surface toward it."""
    robot = load_robot("panda")
    model = CollisionModel(robot, (Obstacle("sphere", (0.0, 0.0, 0.0), radius=0.01),))
    box = next(k for k, item in enumerate(model.geometry.geometryObjects) if "finger" in item.name)
    pair = next(p for p in model.obstacle_pairs if model.pair_shapes[p][0] == box)
    rng = np.random.default_rng(3)
    collision = model.data()
    for q in _postures(robot, 4):
        data = posture_data(robot, q)
        model.place(data, collision)
        placement = collision.geometry.oMg[box]
        half = model.geometry.geometryObjects[box].geometry.halfSide
        # the sphere a few centimetres from a random point of the box, moved through the obstacle
        local = rng.uniform(-1.5, 1.5, 3) * half + rng.normal(size=3) * 0.02
        centre = placement.act(local)
        sphere = int(model.obstacles[0])
        collision.geometry.oMg[sphere] = pin.SE3(np.eye(3), centre)
        contact = model.contact(collision, pair)
        nearest_local = np.clip(local, -half, half)
        gap = float(np.linalg.norm(local - nearest_local))
        if gap < 1e-6:
            continue  # inside the box: no witness by hand
        assert contact.distance == pytest.approx(gap - 0.01, abs=1e-9)
        np.testing.assert_allclose(contact.first, placement.act(nearest_local), atol=1e-9)
        toward = (placement.act(nearest_local) - centre) / gap
        np.testing.assert_allclose(contact.second, centre + 0.01 * toward, atol=1e-9)
        np.testing.assert_allclose(contact.normal, -toward, atol=1e-9)
        np.testing.assert_allclose(contact.second - contact.first,
                                   contact.distance * contact.normal, atol=1e-12)  # fmt: skip


def test_the_broad_phase_never_skips_a_near_pair():
    """Over random postures, every pair coal puts within the distance is among the contacts."""
    for name in ("panda", "ur5", "xarm7", "planar3r"):
        robot = load_robot(name)
        model = CollisionModel(robot, SCENE)
        collision = model.data()
        pairs = np.concatenate([model.obstacle_pairs, model.self_pairs])
        within = 0.08
        near_seen = sent = 0
        for q in _postures(robot, 30, spread=1.0):
            data = posture_data(robot, q)
            kept = {c.pair for c in model.contacts(data, collision, pairs, within)}
            sent += len(model._near(data, collision, pairs, within))
            every = {p for p in pairs if model.contact(collision, p).distance < within}
            assert kept == every, (name, q)
            near_seen += len(every)
        assert near_seen >= 5, name  # the scene does come near these arms
        assert sent < 0.5 * 30 * len(pairs), name  # and the broad phase does leave pairs out


def test_an_arm_without_collision_geometry_gets_capsules_along_its_links():
    robot = load_robot("planar3r")
    model = CollisionModel(robot, (Obstacle("sphere", (0.6, 0.0, 0.9), radius=0.1),))
    assert model.approximated and model.geometry.ngeoms == 4
    radius = CAPSULE_SHARE * reach(robot)[1]
    q = np.array([0.3, 0.9, 0.9])
    pin_model = robot.task_kinematics.model
    data = posture_data(robot, q)
    pin.framesForwardKinematics(pin_model, data, q)
    ends = [data.oMi[j].translation for j in range(1, pin_model.njoints)]
    ends.append(data.oMf[robot.tool_frame_id].translation)
    centre = np.array([0.6, 0.0, 0.9])
    collision = model.data()
    model.place(data, collision)
    for k, pair in enumerate(model.obstacle_pairs):
        start, end = ends[k], ends[k + 1]
        t = np.clip((centre - start) @ (end - start) / np.sum((end - start) ** 2), 0, 1)
        expected = np.linalg.norm(centre - (start + t * (end - start))) - radius - 0.1
        assert model.contact(collision, pair).distance == pytest.approx(expected, abs=1e-9)


def test_a_start_inside_an_obstacle_is_refused_naming_the_link():
    robot = load_robot("panda")
    q0 = robot.start_posture
    data = posture_data(robot, q0)
    elbow = data.oMi[4].translation
    model = CollisionModel(robot, (Obstacle("sphere", tuple(elbow), radius=0.05, name="ball"),))
    with pytest.raises(StartCollisionError) as caught:
        check_start_clear(model, q0)
    error = caught.value
    assert isinstance(error, ConfigurationError)
    assert error.obstacle == "ball" and error.distance < 0
    assert error.link.startswith("panda_link") and "\n" not in str(error)
    assert error.link in str(error) and "ball" in str(error)
    clear = CollisionModel(robot, (Obstacle("sphere", (2.0, 2.0, 2.0), radius=0.05),))
    check_start_clear(clear, q0)  # far away: no error


def test_the_base_is_in_no_arm_obstacle_pair():
    robot = load_robot("panda")
    model = CollisionModel(robot, (Obstacle("sphere", (0.0, 0.0, 0.05), radius=0.2),))
    firsts = {model.joints[model.pair_shapes[p][0]] for p in model.obstacle_pairs}
    assert 0 not in firsts and len(model.obstacle_pairs) == 16
    assert clearances(robot, (), _postures(robot, 2)).tolist() == [np.inf, np.inf]


def test_an_obstacle_wholly_inside_a_link_reads_a_negative_distance():
    """coal measures a mesh as its skin (a positive distance inside); the hull is a solid."""
    robot = load_robot("panda")
    q0 = robot.start_posture
    probe = CollisionModel(robot)
    link = next(k for k, item in enumerate(probe.geometry.geometryObjects)
                if item.name == "panda_link4_0")  # fmt: skip
    collision = probe.data()
    probe.place(posture_data(robot, q0), collision)
    inside = collision.geometry.oMg[link].act(probe.geometry.geometryObjects[link].geometry.center)
    model = CollisionModel(robot, (Obstacle("sphere", tuple(inside), radius=0.005, name="bead"),))
    with pytest.raises(StartCollisionError, match=r"panda_link4.*bead") as caught:
        check_start_clear(model, q0)
    assert caught.value.distance < -0.02  # the bead is deep inside, not at the skin


def test_a_urdf_cylinder_becomes_a_prism_that_contains_it(tmp_path):
    """A sphere beside the cylinder's side, seen across a prism face and across a prism edge: the
    prism's distance is never above the cylinder's, and at most r (1/cos(π/N) − 1) below."""
    from nnac import Robot
    from nnac.model.collision_geometry import PRISM_SIDES

    inertial = ('<inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" '
                'ixz="0" iyz="0"/></inertial>')  # fmt: skip
    urdf = tmp_path / "cylinder.urdf"
    urdf.write_text(
        f'<robot name="c"><link name="base">{inertial}</link><link name="l1">{inertial}'
        '<collision><geometry><cylinder radius="0.1" length="0.4"/></geometry></collision></link>'
        f'<link name="tool"/><joint name="j1" type="revolute"><parent link="base"/>'
        '<child link="l1"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="10" '
        'velocity="1"/></joint><joint name="t" type="fixed"><parent link="l1"/>'
        '<child link="tool"/><origin xyz="0.3 0 0"/></joint></robot>'
    )
    robot = Robot(urdf, tool_frame="tool", axes="x", start_posture=[0.0])
    slack = 0.1 * (1 / np.cos(np.pi / PRISM_SIDES) - 1)
    gaps = []
    for angle in np.linspace(0, 2 * np.pi, 17):  # across vertices (0°) and face middles (22.5°)
        centre = (0.1 + 0.05 + 0.02) * np.array([np.cos(angle), np.sin(angle), 0.0])
        obstacle = Obstacle("sphere", tuple(centre), radius=0.02)
        gaps.append(clearances(robot, (obstacle,), np.zeros((1, 1)))[0] - 0.05)
    assert min(gaps) == pytest.approx(-slack, abs=1e-9)
    assert max(gaps) == pytest.approx(0.0, abs=1e-9)


def test_self_pairs_are_of_different_bodies_that_are_not_parent_and_child():
    """The Panda's 17 shapes on 8 bodies (the hand and its fingers on one): 75 self pairs."""
    robot = load_robot("panda")
    model = CollisionModel(robot)
    parents = list(model.model.parents)
    for pair in model.self_pairs:
        a, b = (int(model.joints[s]) for s in model.pair_shapes[pair])
        assert a != b and parents[a] != b and parents[b] != a, model.describe_pair(pair)
    joints = model.joints
    expected = sum(
        1
        for a in range(len(joints))
        for b in range(a + 1, len(joints))
        if abs(int(joints[a]) - int(joints[b])) > 1  # a serial chain: parent and child differ by 1
    )
    assert len(model.self_pairs) == expected == 75


def _cone(sides: int):
    """A cone's mesh, its apex shared by ``sides`` facets: past 255 coal's hull cannot store the
    apex's neighbours."""
    points = coal.StdVec_Vec3s()
    for angle in 2 * np.pi * np.arange(sides) / sides:
        points.append(np.array([0.1 * np.cos(angle), 0.1 * np.sin(angle), 0.0]))
    points.append(np.array([0.0, 0.0, 0.2]))
    points.append(np.zeros(3))
    triangles = coal.StdVec_Triangle()
    for k in range(sides):
        triangles.append(coal.Triangle(k, (k + 1) % sides, sides))
        triangles.append(coal.Triangle(k, (k + 1) % sides, sides + 1))
    mesh = coal.BVHModelOBBRSS()
    mesh.beginModel(0, 0)
    mesh.addSubModel(points, triangles)
    mesh.endModel()
    return mesh


def test_a_polygonal_hull_measures_what_the_triangulated_one_does():
    """The fallback of mesh_hull (Qhull's merged facets) against the triangulated hull, on a mesh
    where both can be built: coal's distance to random spheres around it agrees."""
    triangulated = _cone(100)
    triangulated.buildConvexHull(True, "Qt")
    polygonal = _cone(100)
    polygonal.buildConvexHull(False, "")
    rng = np.random.default_rng(3)
    for _ in range(40):
        direction = rng.normal(size=3)
        centre = 0.15 * direction / np.linalg.norm(direction) + np.array([0.0, 0.0, 0.1])
        sphere, where = coal.Sphere(0.01), coal.Transform3s(np.eye(3), centre)
        distances = []
        for hull in (triangulated.convex, polygonal.convex):
            result = coal.DistanceResult()
            coal.distance(hull, coal.Transform3s(), sphere, where, coal.DistanceRequest(), result)
            distances.append(result.min_distance)
        assert distances[1] == pytest.approx(distances[0], abs=1e-7)


def test_a_mesh_whose_hull_coal_cannot_hold_is_one_line_naming_it():
    assert isinstance(mesh_hull(_cone(100), "cone"), coal.ConvexBase)
    with pytest.raises(UrdfError, match=r"collision mesh 'cone': coal cannot build its convex hull "
                       r"\(Too many neighbors.\); simplify the mesh") as caught:  # fmt: skip
        mesh_hull(_cone(300), "cone")
    assert "\n" not in str(caught.value)


def test_an_arm_whose_mesh_coal_triangulates_too_finely_still_gets_its_hull():
    """centauro_arm's pelvis: its triangulated hull has a vertex of more than 255 neighbours."""
    model = CollisionModel(load_robot("centauro_arm"))
    names = [item.name for item in model.geometry.geometryObjects]
    assert isinstance(model.shapes[names.index("pelvis_0")], coal.ConvexBase)
