"""The MuJoCo plant: the same arm as Pinocchio's (checked at load), joint by joint, with MuJoCo's
own limits, and a mismatch that changes the plant alone.

Every expected value here is computed independently of the MuJoCo plant: Pinocchio's kinematics,
M(q), g(q) and an RK4 integration of its ABA.
"""

from __future__ import annotations

import warnings

import numpy as np
import pinocchio as pin
import pytest

mujoco = pytest.importorskip("mujoco")

from conftest import load_robot, random_arm, random_configuration  # noqa: E402

from nnac import Robot  # noqa: E402
from nnac.exceptions import (  # noqa: E402
    ConfigurationError,
    NnacWarning,
    PlantMismatchError,
    ShapeError,
)
from nnac.model.catalog import shipped_robots_dir  # noqa: E402
from nnac.sim.mujoco_plant import MujocoPlant  # noqa: E402
from nnac.sim.plant import Plant  # noqa: E402
from nnac.sim.plant_options import PlantOptions  # noqa: E402
from nnac.sim.plants import SimulatedPlant, make_plant  # noqa: E402

MUJOCO = PlantOptions(engine="mujoco")


def _tool_pose(plant: MujocoPlant, q: np.ndarray):
    """MuJoCo's tool body position [m] and rotation at q."""
    data = mujoco.MjData(plant.model)
    data.qpos[plant.arm.joints.qpos] = q
    mujoco.mj_kinematics(plant.model, data)
    body = plant.arm.tool_body
    return data.xpos[body].copy(), data.xmat[body].reshape(3, 3).copy()


def _pinocchio_tool_pose(robot: Robot, q: np.ndarray):
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    placement = data.oMf[robot.tool_frame_id]
    return placement.translation.copy(), placement.rotation.copy()


@pytest.mark.parametrize(
    "robot",
    [
        pytest.param(lambda: load_robot("planar3r"), id="planar3r"),
        pytest.param(lambda: random_arm(4, 6), id="random-6"),
        pytest.param(lambda: load_robot("kinova"), id="kinova-continuous"),  # 3 continuous joints
        pytest.param(  # a locked joint at a value other than 0: its body turned there
            lambda: Robot.load("panda", locked_joints={"panda_joint7": 0.6}), id="panda-locked"
        ),
    ],
)
def test_joint_map_and_tool_frame_match_pinocchio(robot, rng):
    robot = robot()
    plant = MujocoPlant(robot, 1e-3)
    assert plant.model.nq == plant.model.nv == robot.n  # one coordinate per joint, no more
    for _ in range(5):
        q = random_configuration(robot, rng, spread=4.0)  # beyond ±π on a continuous joint
        position, rotation = _tool_pose(plant, q)
        expected_position, expected_rotation = _pinocchio_tool_pose(robot, q)
        np.testing.assert_allclose(position, expected_position, atol=1e-12)
        np.testing.assert_allclose(rotation, expected_rotation, atol=1e-12)


def test_continuous_joints_have_no_limit_in_mujoco():
    robot = load_robot("kinova")
    plant = MujocoPlant(robot, 1e-3)
    for name, dof in zip(robot.joint_names, plant.arm.joints.qpos):
        joint = next(j for j in range(plant.model.njnt) if plant.model.jnt_qposadr[j] == dof)
        continuous = name in robot.description.continuous_joints
        assert bool(plant.model.jnt_limited[joint]) is not continuous


def test_a_perturbed_inertia_is_refused_naming_its_joint(tmp_path):
    # Pinocchio's model of the arm is changed after loading; MuJoCo reads the URDF as it is
    urdf = tmp_path / "planar.urdf"
    urdf.write_text((shipped_robots_dir() / "planar3r.urdf").read_text(encoding="utf-8"))
    for joint in (1, 3):
        robot = Robot(urdf, tool_frame="tool", axes="xz")
        inertia = robot.model.inertias[joint]
        robot.model.inertias[joint] = pin.Inertia(
            inertia.mass * 1.001, inertia.lever, inertia.inertia
        )
        with pytest.raises(PlantMismatchError, match=robot.joint_names[joint - 1]) as caught:
            MujocoPlant(robot, 1e-3)
        assert caught.value.joint == robot.joint_names[joint - 1]
        assert "\n" not in str(caught.value)


def test_an_inertia_mujoco_must_move_is_refused(odd_arm):
    robot = Robot(odd_arm, tool_frame="tool", axes="xz")  # its first link breaks I1 + I2 >= I3
    with pytest.warns(UserWarning, match="link1"), pytest.raises(PlantMismatchError):
        MujocoPlant(robot, 1e-3)


def test_an_asked_mismatch_lets_a_disagreeing_arm_run(odd_arm):
    robot = Robot(odd_arm, tool_frame="tool", axes="xz")
    with pytest.warns(UserWarning, match="mismatch was asked"):
        MujocoPlant(robot, 1e-3, options=PlantOptions(engine="mujoco", armature=0.01))


def _rk4_free_fall(robot: Robot, q: np.ndarray, duration: float, h: float) -> np.ndarray:
    """Pinocchio's plant, zero torque, RK4 (its own integrator, not MuJoCo's)."""
    plant = Plant(robot, h, integrator="rk4", joint_stops=False)
    qd, zero = np.zeros(robot.n), np.zeros(robot.n)
    for k in range(round(duration / h)):
        q, qd = plant.step(q, qd, zero, k * h)
    return q


def _mujoco_free_fall(robot, q, duration, h, substeps=1, integrator="implicitfast"):
    plant = MujocoPlant(robot, h, substeps=substeps, integrator=integrator, joint_stops=False)
    qd, zero = np.zeros(robot.n), np.zeros(robot.n)
    for k in range(round(duration / h)):
        q, qd = plant.step(q, qd, zero, k * h)
    return q


def test_free_fall_matches_pinocchio_rk4():
    # the planar arm (no friction in its URDF) falls for 0.3 s from the paper's start. MuJoCo's
    # implicitfast is first-order: its error at h is about twice the change from h to h/2 and
    # halves with h; MuJoCo's own rk4 is fourth-order and agrees with Pinocchio's to round-off
    robot = load_robot("planar3r")
    q0, duration, h = np.array([0.3, 0.9, 0.9]), 0.3, 1e-3
    reference = _rk4_free_fall(robot, q0.copy(), duration, h / 4)
    coarse = _mujoco_free_fall(robot, q0.copy(), duration, h)
    fine = _mujoco_free_fall(robot, q0.copy(), duration, h, substeps=2)
    error_coarse = np.abs(coarse - reference).max()
    error_fine = np.abs(fine - reference).max()
    assert error_coarse < 3 * np.abs(coarse - fine).max()
    assert 0.4 < error_fine / error_coarse < 0.6  # first order
    rk4 = _mujoco_free_fall(robot, q0.copy(), duration, h, integrator="rk4")
    assert np.abs(rk4 - reference).max() < 1e-9


def test_joint_limits_are_enforced_by_mujoco():
    # the planar arm's base joint pulled 0.5 rad past its upper limit (π) by a PD with gravity
    # compensation. Past the limit MuJoCo's soft constraint gives, in the constraint's space,
    # a = (1 − d)·a0 + d·a_ref with a_ref = −k·r (at rest), k = 1/(d_max·τ_c)², τ_c = 0.02 s
    # (solref), d between 0.9 and d_max = 0.95 (solimp): at rest a = 0, so the penetration is
    # r = (1 − d)/d · a0 / k, a0 the joint's acceleration without the limit (from Pinocchio's M)
    robot = load_robot("planar3r")
    truth, target = robot.ground_truth, np.array([np.pi + 0.5, 0.9, 0.9])

    def pull(joint_stops):
        plant = MujocoPlant(robot, 1e-3, joint_stops=joint_stops)
        q, qd, stopped = np.array([2.8, 0.9, 0.9]), np.zeros(3), False
        for k in range(4000):
            tau = truth.gravity(q) + 20 * (target - q) - 5 * qd
            q, qd = plant.step(q, qd, tau, k * 1e-3)
            stopped = stopped or plant.stopped
        return q, tau, stopped

    q, tau, stopped = pull(True)
    a0 = np.linalg.solve(truth.mass_matrix(q), tau - truth.gravity(q))[0]
    k = 1 / (0.95 * 0.02) ** 2
    least, most = (0.05 / 0.95) * a0 / k, (0.1 / 0.9) * a0 / k
    assert stopped
    assert 0.95 * least < q[0] - robot.upper_limits[0] < 1.05 * most
    free, _, free_stopped = pull(False)
    assert not free_stopped and free[0] == pytest.approx(target[0], abs=0.01)


def test_an_unstable_state_is_not_reset_but_left_to_the_loop():
    # gains far too high for the folded arm's last link: MuJoCo would reset to q = 0 and go on
    robot = load_robot("planar3r")
    plant, truth = MujocoPlant(robot, 1e-3), robot.ground_truth
    q, qd, target = np.array([0.3, 2.9, 0.3]), np.zeros(3), np.array([0.3, 2.9, 0.3])
    said, previous = [], mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(said.append)  # MuJoCo's own would write MUJOCO_LOG.TXT here
    try:
        for k in range(200):
            q, qd = plant.step(q, qd, truth.gravity(q) + 200 * (target - q) - 40 * qd, k * 1e-3)
    finally:
        mujoco.set_mju_user_warning(previous)
    assert not np.all(np.isfinite(q))
    assert any("unstable" in text for text in said)


def test_the_plant_does_not_clip_torques():
    # effort clipping is the loop's job on either plant: a torque over the URDF limit acts whole
    robot = load_robot("planar3r")
    q = np.array([0.3, 0.9, 0.9])
    tau = 3 * robot.effort_limits * np.array([1.0, 0.0, 0.0])
    _, qd = MujocoPlant(robot, 1e-4).step(q, np.zeros(3), tau)
    expected = np.linalg.solve(
        robot.ground_truth.mass_matrix(q), tau - robot.ground_truth.gravity(q)
    )
    np.testing.assert_allclose(qd / 1e-4, expected, rtol=1e-3)


def test_armature_and_mass_scale_change_the_plant_as_physics_says():
    # one step from rest: q̈ solves (s·M + A) q̈ = τ − s·g, with M, g from Pinocchio
    robot = random_arm(2, 5)
    q, h = robot.start_posture, 1e-4
    armature, scale = 0.05 * np.arange(1, robot.n + 1), 1.3
    tau = 0.5 * robot.effort_limits * np.cos(np.arange(robot.n))
    options = PlantOptions(engine="mujoco", armature=tuple(armature), mass_scale=scale)
    _, qd = MujocoPlant(robot, h, options=options).step(q, np.zeros(robot.n), tau)
    mass, gravity = robot.ground_truth.mass_matrix(q), robot.ground_truth.gravity(q)
    expected = np.linalg.solve(scale * mass + np.diag(armature), tau - scale * gravity)
    np.testing.assert_allclose(qd / h, expected, rtol=1e-9)
    nominal = np.linalg.solve(mass, tau - gravity)
    assert np.abs(expected - nominal).max() > 1e-2 * np.abs(nominal).max()  # it did change


def test_damping_and_friction_options_replace_the_urdfs():
    robot = load_robot("xarm7")
    options = PlantOptions(engine="mujoco", joint_damping=0.1, joint_friction=(0.1,) * 7)
    plant = MujocoPlant(robot, 1e-3, options=options)
    np.testing.assert_array_equal(plant.model.dof_damping[plant.arm.joints.dof], 0.1)
    np.testing.assert_array_equal(plant.model.dof_frictionloss[plant.arm.joints.dof], 0.1)
    nominal = MujocoPlant(robot, 1e-3)  # the URDF's <dynamics>, mapped joint by joint
    np.testing.assert_array_equal(nominal.model.dof_damping[nominal.arm.joints.dof], robot.damping)
    np.testing.assert_array_equal(
        nominal.model.dof_frictionloss[nominal.arm.joints.dof], robot.coulomb_friction
    )


def test_a_per_joint_option_of_the_wrong_length_is_refused():
    with pytest.raises(ShapeError, match=r"plant\.armature"):
        MujocoPlant(load_robot("planar3r"), 1e-3, options=PlantOptions("mujoco", armature=(1, 2)))


def test_a_mismatch_on_the_pinocchio_plant_is_refused_in_one_line():
    with pytest.raises(ConfigurationError, match='engine = "mujoco"'):
        make_plant(load_robot("planar3r"), 1e-3, PlantOptions(armature=0.1))


def test_both_plants_satisfy_the_protocol():
    robot = load_robot("planar3r")
    for options in (PlantOptions(), MUJOCO):
        plant = make_plant(robot, 1e-3, options)
        assert isinstance(plant, SimulatedPlant)
        assert plant.engine == options.engine


def test_integrators_and_timestep():
    robot = load_robot("planar3r")
    assert make_plant(robot, 2e-3, MUJOCO).integrator == "implicitfast"
    plant = make_plant(robot, 2e-3, MUJOCO, integrator="implicit", substeps=4)
    assert plant.model.opt.timestep == pytest.approx(5e-4)
    assert plant.model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICIT
    with pytest.raises(ConfigurationError, match="implicitfast"):
        MujocoPlant(robot, 1e-3, integrator="leapfrog")
    assert plant.model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT  # contacts off
    contacts = MujocoPlant(robot, 1e-3, options=PlantOptions("mujoco", contacts=True))
    assert not contacts.model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    assert mujoco.mj_name2id(contacts.model, mujoco.mjtObj.mjOBJ_GEOM, "nnac_ground") >= 0


def test_gravity_is_pinocchios():
    robot = load_robot("planar3r")
    plant = MujocoPlant(robot, 1e-3)
    np.testing.assert_array_equal(plant.model.opt.gravity, robot.model.gravity.linear)


def test_a_joint_held_a_little_past_its_limit_is_named():
    # MuJoCo's soft limits hold a joint slightly past the limit, where Pinocchio's stops hold it
    # exactly at it: the verdict names the joint either way
    from nnac.sim.verdict import joints_at_limits

    robot = load_robot("planar3r")
    q = np.tile([0.3, 0.9, 0.9], (10, 1))
    q[:5, 1] = robot.upper_limits[1] + 2e-3  # past it, as a soft limit leaves it
    q[5:7, 2] = robot.lower_limits[2]  # exactly at it, as a stop leaves it
    assert joints_at_limits(q, robot) == [
        f"'joint2' at its upper limit {robot.upper_limits[1]:.4g} rad in 50.0% of the steps",
        f"'joint3' at its lower limit {robot.lower_limits[2]:.4g} rad in 20.0% of the steps",
    ]


def test_a_mesh_nnac_cannot_find_is_left_out_unless_contacts_need_it(tmp_path):
    # the dynamics need no mesh: a missing one is dropped; contacts need the collision shapes
    from nnac.exceptions import UrdfError

    text = (shipped_robots_dir() / "planar3r.urdf").read_text(encoding="utf-8")
    shape = '<geometry><mesh filename="meshes/absent.stl"/></geometry>'
    extra = f"<visual>{shape}</visual><collision>{shape}</collision>"
    urdf = tmp_path / "planar.urdf"
    urdf.write_text(text.replace('<link name="link2">', f'<link name="link2">{extra}', 1))
    robot = Robot(urdf, tool_frame="tool", axes="xz")
    plant = MujocoPlant(robot, 1e-3)
    assert plant.arm.dropped_meshes == ("meshes/absent.stl", "meshes/absent.stl")
    with pytest.raises(UrdfError, match=r"absent\.stl"):
        MujocoPlant(robot, 1e-3, options=PlantOptions("mujoco", contacts=True))


def test_a_payload_weighs_on_the_tool_from_its_time_on():
    # one short step from rest at the paper's start, before and after the payload's time: MuJoCo's
    # q̈ against Pinocchio's plant with the same point mass on the tool frame (its own model of it)
    robot, h = load_robot("planar3r"), 1e-5
    q, rest, tau = np.array([0.3, 0.9, 0.9]), np.zeros(3), np.zeros(3)
    mujoco_plant = MujocoPlant(robot, h, payload_mass=2.0, payload_time=1.0)
    pinocchio_plant = Plant(robot, h, payload_mass=2.0, payload_time=1.0)
    for time in (0.5, 1.5):
        _, qd = mujoco_plant.step(q, rest, tau, time)
        _, expected = pinocchio_plant.step(q, rest, tau, time)
        np.testing.assert_allclose(qd / h, expected / h, rtol=1e-4)
    free = Plant(robot, h).step(q, rest, tau)[1]
    assert np.abs(expected - free).max() > 0.05 * np.abs(free).max()  # the payload did weigh


def test_mujocos_integrator_asked_of_the_pinocchio_plant_says_where_it_is():
    with pytest.raises(ConfigurationError, match="implicitfast is MuJoCo's: --plant mujoco"):
        make_plant(load_robot("planar3r"), 1e-3, PlantOptions(), integrator="implicitfast")


def test_mujocos_warnings_are_nnac_warnings_not_a_file_or_stdout(tmp_path, monkeypatch, capfd):
    # MuJoCo's own handler prints on stdout (nnac run --json keeps it for the JSON) and appends
    # to MUJOCO_LOG.TXT in the working directory
    monkeypatch.chdir(tmp_path)
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(None)
    robot = load_robot("planar3r")
    try:
        plant, truth = MujocoPlant(robot, 1e-3), robot.ground_truth
        q, qd, target = np.array([0.3, 2.9, 0.3]), np.zeros(3), np.array([0.3, 2.9, 0.3])
        with pytest.warns(NnacWarning, match="MuJoCo: .*unstable"):
            for k in range(200):
                q, qd = plant.step(q, qd, truth.gravity(q) + 200 * (target - q) - 40 * qd, k * 1e-3)
    finally:
        mujoco.set_mju_user_warning(previous)
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
    assert "unstable" not in capfd.readouterr().out


def _cube_stl(path, half: float) -> None:
    """A binary STL cube (MuJoCo reads no ASCII STL) of half-side ``half`` [m] at its origin."""
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * half
    faces = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1), (2, 3, 7),
             (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]  # fmt: skip
    record = np.zeros(len(faces), dtype=[("normal", "<f4", 3), ("points", "<f4", (3, 3)),
                                         ("attribute", "<u2")])  # fmt: skip
    record["points"] = corners[np.array(faces)]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(bytes(80) + np.uint32(len(faces)).tobytes() + record.tobytes())


def test_two_meshes_of_one_file_name_stay_two_meshes(tmp_path):
    # a link's visual a/x.stl and collision b/x.stl: MuJoCo must get each file, not one for both
    _cube_stl(tmp_path / "a" / "x.stl", 0.01)
    _cube_stl(tmp_path / "b" / "x.stl", 0.15)
    text = (shipped_robots_dir() / "planar3r.urdf").read_text(encoding="utf-8")
    extra = ('<visual><geometry><mesh filename="a/x.stl"/></geometry></visual>'
             '<collision><geometry><mesh filename="b/x.stl"/></geometry></collision>')  # fmt: skip
    urdf = tmp_path / "planar.urdf"
    urdf.write_text(text.replace('<link name="link2">', f'<link name="link2">{extra}', 1))
    robot = Robot(urdf, tool_frame="tool", axes="xz")
    model = MujocoPlant(robot, 1e-3, options=PlantOptions("mujoco", contacts=True)).model
    extents = sorted(
        float(np.ptp(model.mesh_vert[model.mesh_vertadr[k] : model.mesh_vertadr[k] + model.mesh_vertnum[k]], axis=0).max())
        for k in range(model.nmesh)
    )  # fmt: skip
    assert extents == pytest.approx([0.02, 0.30])


def test_an_inertia_moved_on_a_part_no_joint_carries_is_not_named(tmp_path):
    # a part fixed to the base (TIAGo's antennas) whose inertia MuJoCo must move: it changes no
    # dynamics of the arm, so the load is quiet about it and the check passes
    text = (shipped_robots_dir() / "planar3r.urdf").read_text(encoding="utf-8")
    antenna = ('<link name="antenna"><inertial><mass value="0.1"/><inertia ixx="0.001" ixy="0" '
               'ixz="0" iyy="0.001" iyz="0" izz="0.04"/></inertial></link>'
               '<joint name="antenna_joint" type="fixed"><parent link="base_link"/>'
               '<child link="antenna"/></joint>')  # fmt: skip
    urdf = tmp_path / "planar.urdf"
    urdf.write_text(text.replace("</robot>", f"{antenna}</robot>"), encoding="utf-8")
    robot = Robot(urdf, tool_frame="tool", axes="xz")
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        plant = MujocoPlant(robot, 1e-3)
    assert plant.arm.adjusted_links == ()
    assert not [w for w in said if "MuJoCo does not take the inertia" in str(w.message)]
