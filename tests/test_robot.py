"""The robot layer: kinematics against independent computations, ground truth against its properties."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import load_robot, random_configuration

from nnac import Robot
from nnac.model.catalog import robot_names
from nnac.model.urdf import yourdfpy_tool_position

L1, L2, L3 = 0.5, 0.4, 0.3


def closed_form_planar3r(q: np.ndarray) -> np.ndarray:
    a1, a2, a3 = q[0], q[0] + q[1], q[0] + q[1] + q[2]
    return np.array(
        [
            L1 * np.cos(a1) + L2 * np.cos(a2) + L3 * np.cos(a3),
            L1 * np.sin(a1) + L2 * np.sin(a2) + L3 * np.sin(a3),
        ]
    )


def test_planar3r_matches_closed_form(planar3r, rng):
    for _ in range(50):
        q = rng.uniform(-np.pi, np.pi, 3)
        np.testing.assert_allclose(
            planar3r.position(q), closed_form_planar3r(q), atol=1e-12, rtol=0
        )
        full = planar3r.tool_position(q)
        assert abs(full[1]) < 1e-12  # the arm stays in the x-z plane


def test_planar3r_inertial_parameters(planar3r):
    masses = [inertia.mass for inertia in planar3r.model.inertias[1:]]
    np.testing.assert_allclose(masses, [2.0, 1.5, 1.0])
    for inertia, length, mass in zip(planar3r.model.inertias[1:], (L1, L2, L3), masses):
        np.testing.assert_allclose(inertia.lever, [length / 2, 0, 0])
        across = mass * length**2 / 12
        np.testing.assert_allclose(np.diag(inertia.inertia), [0.001, across, across])
    np.testing.assert_allclose(planar3r.effort_limits, 200.0)
    np.testing.assert_allclose(planar3r.upper_limits, np.pi)
    np.testing.assert_allclose(planar3r.lower_limits, -np.pi)


def test_planar3r_gravity_is_minus_z(planar3r):
    # Arm stretched horizontally along +x: gravity pulls the tip down, i.e. toward negative q1.
    # Static torque at joint 1 = sum of m_i g x_com_i.
    g = 9.81
    expected = g * (2.0 * 0.25 + 1.5 * (0.5 + 0.2) + 1.0 * (0.9 + 0.15))
    tau = planar3r.gravity(np.zeros(3))
    assert tau[0] == pytest.approx(expected, rel=1e-3)


@pytest.mark.parametrize("name", ["planar3r", "panda", "ur5", "xarm7"])
def test_pinocchio_and_yourdfpy_agree_on_forward_kinematics(name, rng):
    robot = load_robot(name)
    for _ in range(10):
        q = random_configuration(robot, rng)
        values = dict(zip(robot.joint_names, q))
        values.update(robot.locked_joints)
        theirs = yourdfpy_tool_position(robot.description, values, robot.tool_frame)
        np.testing.assert_allclose(robot.tool_position(q), theirs, atol=1e-9, rtol=0)


def test_panda_loads_with_fingers_locked():
    panda = load_robot("panda")
    assert panda.n == 7
    assert not any("finger" in name for name in panda.joint_names)


def _central_difference(function, q: np.ndarray, step: float = 1e-6) -> np.ndarray:
    columns = []
    for k in range(q.size):
        dq = np.zeros_like(q)
        dq[k] = step
        columns.append((function(q + dq) - function(q - dq)) / (2 * step))
    return np.stack(columns, axis=-1)


def _relative_error(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-12))


@pytest.mark.parametrize("name", robot_names())
def test_jacobian_matches_central_differences(name, rng):
    robot = load_robot(name)
    for _ in range(5):
        q = random_configuration(robot, rng)
        numeric = _central_difference(robot.position, q)
        assert _relative_error(robot.jacobian(q), numeric) < 1e-6


@pytest.mark.parametrize("name", robot_names())
def test_jacobian_time_derivative_matches_central_differences(name, rng):
    robot = load_robot(name)
    step = 1e-6
    for _ in range(5):
        q = random_configuration(robot, rng)
        qd = rng.normal(size=robot.n)
        numeric = (robot.jacobian(q + step * qd) - robot.jacobian(q - step * qd)) / (2 * step)
        assert _relative_error(robot.jacobian_time_derivative(q, qd), numeric) < 1e-6


@pytest.mark.parametrize("name", robot_names())
def test_jacobian_partial_derivatives_match_central_differences(name, rng):
    robot = load_robot(name)
    q = random_configuration(robot, rng)
    exact = robot.jacobian_derivatives(q)
    numeric = np.moveaxis(_central_difference(robot.jacobian, q), -1, 0)  # (n, m, n)
    assert exact.shape == (robot.n, robot.m, robot.n)
    assert _relative_error(exact, numeric) < 1e-6


def test_jacobian_derivatives_take_one_pass_and_match_on_every_collection_and_random_arm(
    tmp_path, rng
):
    """The one-pass kinematic Hessian, read with the layout found at first use, on arms of every
    shape (prismatic joints, locked fingers, 2 to 10 joints): central differences to 1e-6."""
    import warnings

    from nnac import Robot
    from nnac.model.collection import example_robot_data_arms, random_arms

    entries = example_robot_data_arms() + random_arms(tmp_path, 6, first_seed=40)
    for entry in entries:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            robot = Robot(entry.urdf, tool_frame=entry.tool, axes=entry.axes)
        q = random_configuration(robot, rng)
        exact = robot.jacobian_derivatives(q)
        numeric = np.moveaxis(_central_difference(robot.jacobian, q), -1, 0)
        assert _relative_error(exact, numeric) < 1e-6, entry.name
        assert robot.task_kinematics._hessians.layout != "n-pass", (
            entry.name
        )  # the one-pass tensor is used


def test_a_kinematic_hessian_that_disagrees_falls_back_to_n_passes(monkeypatch, rng):
    from nnac import Robot
    from nnac.model import jacobian_derivatives

    monkeypatch.setattr(
        jacobian_derivatives, "_arranged", lambda buffer, layout, n: np.zeros((n, 6, n))
    )
    robot = Robot.load("panda")  # a fresh robot: its layout is found under the patch
    q = random_configuration(robot, rng)
    exact = robot.jacobian_derivatives(q)
    assert robot.task_kinematics._hessians.layout == "n-pass"
    numeric = np.moveaxis(_central_difference(robot.jacobian, q), -1, 0)
    assert _relative_error(exact, numeric) < 1e-6


def test_a_kinematic_hessian_with_honest_strides_is_read_as_given(monkeypatch, rng):
    """A binding that hands over the tensor with strides that say its layout ("strided") gives the
    same task rows of ∂J/∂q as the column-major reading does on this one."""
    from nnac.model import jacobian_derivatives

    buffer_of = jacobian_derivatives._hessian_buffer

    def strided(model, data, frame, q):
        return buffer_of(model, data, frame, q).ravel(order="C").reshape((6, model.nv, -1),
                                                                        order="F")  # fmt: skip

    monkeypatch.setattr(jacobian_derivatives, "_hessian_buffer", strided)
    for orientation in ("none", "full"):
        robot = Robot.load("panda", orientation=orientation)
        q = random_configuration(robot, rng)
        exact = robot.jacobian_derivatives(q)
        assert robot.task_kinematics._hessians.layout == "strided"
        numeric = np.moveaxis(_central_difference(robot.jacobian, q), -1, 0)
        assert _relative_error(exact, numeric) < 1e-6


@pytest.mark.parametrize("name", robot_names())
def test_mdot_minus_two_c_is_skew(name, rng):
    robot = load_robot(name)
    step = 1e-6
    for _ in range(3):
        q = random_configuration(robot, rng)
        qd = rng.normal(size=robot.n)
        m_dot = (robot.mass_matrix(q + step * qd) - robot.mass_matrix(q - step * qd)) / (2 * step)
        skew = m_dot - 2 * robot.coriolis_matrix(q, qd)
        assert np.max(np.abs(skew + skew.T)) < 1e-6 * max(1.0, np.max(np.abs(m_dot)))


def test_coriolis_matrix_gives_the_rnea_velocity_terms(planar3r, rng):
    import pinocchio as pin

    q, qd = rng.normal(size=3), rng.normal(size=3)
    rnea = pin.rnea(planar3r.model, planar3r.model.createData(), q, qd, np.zeros(3))
    np.testing.assert_allclose(
        planar3r.coriolis_matrix(q, qd) @ qd + planar3r.gravity(q), rnea, atol=1e-12
    )


def test_forward_dynamics_inverts_the_equation_of_motion(planar3r, rng):
    q, qd, tau = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3) * 10
    qdd = planar3r.forward_dynamics(q, qd, tau)
    lhs = planar3r.mass_matrix(q) @ qdd + planar3r.coriolis_matrix(q, qd) @ qd + planar3r.gravity(q)
    np.testing.assert_allclose(lhs, tau, atol=1e-10)


def test_friction_enters_the_plant(rng):
    xarm = load_robot("xarm7")
    q, qd, tau = random_configuration(xarm, rng), rng.normal(size=7), rng.normal(size=7)
    qdd = xarm.forward_dynamics(q, qd, tau)
    lhs = xarm.mass_matrix(q) @ qdd + xarm.coriolis_matrix(q, qd) @ qd + xarm.bias_torque(q, qd)
    np.testing.assert_allclose(lhs, tau, atol=1e-9)
    assert np.all(xarm.friction(qd) * qd > 0)  # friction opposes the motion


def test_cartesian_model_is_spd_and_consistent_with_joint_dynamics(rng):
    # planar3r with two task axes has a redundant J; a two-axis task on the first two joints of a
    # square arm is built from the same URDF by locking joint 3.
    from nnac import Robot
    from nnac.model.catalog import resolve

    arm = Robot(
        resolve("planar3r").urdf, tool_frame="tool", axes="xz", locked_joints={"joint3": 0.4}
    )
    for _ in range(10):
        q = rng.uniform(-2, 2, 2)
        if abs(np.sin(q[1])) < 0.2:  # keep away from the elbow singularity
            continue
        qd = rng.normal(size=2)
        model = arm.cartesian_model(q, qd)
        np.testing.assert_allclose(model.inertia, model.inertia.T, atol=1e-12)
        assert np.all(np.linalg.eigvalsh(model.inertia) > 0)
        # M* ẍ + C* ẋ + H* = J⁻ᵀ τ for any τ, with ẍ = J q̈ + J̇ q̇.
        tau = rng.normal(size=2) * 5
        qdd = arm.forward_dynamics(q, qd, tau)
        jac, j_dot = arm.jacobian(q), arm.jacobian_time_derivative(q, qd)
        x_dd, x_d = jac @ qdd + j_dot @ qd, jac @ qd
        lhs = model.inertia @ x_dd + model.coriolis @ x_d + model.bias
        np.testing.assert_allclose(lhs, np.linalg.solve(jac.T, tau), atol=1e-9)


def test_operational_space_model_reproduces_task_acceleration(planar3r, rng):
    # For τ = Jᵀ F alone, the task acceleration obeys Λ ẍ + μ + p = F.
    for _ in range(5):
        q, qd = rng.uniform(-2, 2, 3), rng.normal(size=3)
        force = rng.normal(size=2) * 5
        osm = planar3r.operational_space_model(q, qd)
        jac = planar3r.jacobian(q)
        qdd = planar3r.forward_dynamics(q, qd, jac.T @ force)
        x_dd = jac @ qdd + planar3r.jacobian_time_derivative(q, qd) @ qd
        np.testing.assert_allclose(osm.inertia @ x_dd + osm.coriolis + osm.bias, force, atol=1e-9)
        assert np.all(np.linalg.eigvalsh(osm.inertia) > 0)


def test_continuous_joints_become_one_angle(tmp_path):
    from nnac import Robot

    text = tmp_path / "c.urdf"
    text.write_text(
        """<robot name="c">
  <link name="base"/>
  <link name="l1"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="tip"/>
  <joint name="j1" type="continuous"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/></joint>
  <joint name="t" type="fixed"><parent link="l1"/><child link="tip"/><origin xyz="0.5 0 0"/></joint>
</robot>"""
    )
    robot = Robot(text, tool_frame="tip", axes="x")
    assert robot.n == 1 and robot.model.nq == 1
    assert robot.description.continuous_joints == ("j1",)
    # The angle is a plain real: 2π + a gives the same position as a, and -7 rad is allowed.
    np.testing.assert_allclose(robot.position(np.array([2 * np.pi + 0.3])), 0.5 * np.cos(0.3))
    np.testing.assert_allclose(robot.position(np.array([-7.0])), 0.5 * np.cos(-7.0))
    assert np.isinf(robot.upper_limits[0]) or robot.upper_limits[0] > 1e9


@pytest.mark.parametrize("orientation", ["none", "full", "axis"])
def test_kinematics_results_are_not_overwritten_by_the_next_call(orientation):
    """x, J, J̇ and ∂J/∂q are the caller's arrays, not views of Pinocchio's data."""
    robot = Robot.load("panda", orientation=orientation)
    q1 = robot.start_posture
    first = [*robot.kinematics(q1), robot.jacobian_time_derivative(q1, np.ones(7)),
             *robot.kinematics_and_derivatives(q1)]  # fmt: skip
    kept = [a.copy() for a in first]
    robot.kinematics(q1 + 0.3)
    robot.jacobian_time_derivative(q1 + 0.3, np.ones(7))
    robot.kinematics_and_derivatives(q1 + 0.3)
    for array, copy in zip(first, kept):
        np.testing.assert_array_equal(array, copy)
