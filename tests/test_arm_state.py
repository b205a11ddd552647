"""The arm's state that a criterion reading the arm receives (nnac.model.arm_state): a body point's
Jacobian and its derivatives against central differences of Pinocchio's placements, the tool's
second derivatives against central differences of Pinocchio's first, on arms with revolute and
prismatic joints, and the task's own pass giving the same state as a pass of its own."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import load_robot, random_arm

from nnac.model.arm_state import point_second_derivatives
from nnac.model.jacobian_derivatives import derivatives_by_velocity
from nnac.model.robot import Robot

STEP = 1e-6


def _arms():
    return {"panda": load_robot("panda"), "ur5": load_robot("ur5"), "random7": random_arm(1, 7)}


def _point(robot, joint: int, local: np.ndarray, q: np.ndarray) -> np.ndarray:
    """The world position [m] of the point at ``local`` in joint ``joint``'s frame, at q (a
    pass of its own, independent of the state's)."""
    model = robot.task_kinematics.model
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    return data.oMi[joint].act(local)


def _posture(robot) -> np.ndarray:
    return robot.start_posture + 0.07 * np.sin(np.arange(1.0, robot.n + 1))


@pytest.mark.parametrize("name", ["panda", "ur5", "random7"])
def test_point_jacobian_and_its_derivatives_agree_with_central_differences(name):
    robot = _arms()[name]
    kinematics = robot.task_kinematics
    q = _posture(robot)
    local = np.array([0.04, -0.03, 0.05])
    for joint in range(2, kinematics.model.njoints):
        state = kinematics.arm_state(q, kinematics.model.createData())
        point = _point(robot, joint, local, q)
        jacobian = state.point_jacobian(joint, point)
        columns = [(_point(robot, joint, local, q + STEP * e) - _point(robot, joint, local, q - STEP * e))
                   / (2 * STEP) for e in np.eye(robot.n)]  # fmt: skip
        np.testing.assert_allclose(jacobian, np.stack(columns, axis=1), atol=1e-8)

        def jacobian_at(qq, joint=joint):
            moved = kinematics.arm_state(qq, kinematics.model.createData())
            return moved.point_jacobian(joint, _point(robot, joint, local, qq))

        derivatives = state.point_jacobian_derivatives(joint, point)
        expected = [(jacobian_at(q + STEP * e) - jacobian_at(q - STEP * e)) / (2 * STEP)
                    for e in np.eye(robot.n)]  # fmt: skip
        np.testing.assert_allclose(derivatives, np.stack(expected), atol=1e-7)


def test_prismatic_joints_have_zero_axes_and_exact_derivatives(tmp_path):
    """A chain with a prismatic joint between revolute ones."""
    urdf = tmp_path / "rpr.urdf"
    link = '<link name="{0}"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>'
    joint = ('<joint name="{0}" type="{1}"><parent link="{2}"/><child link="{3}"/>'
             '<origin xyz="{4}"/><axis xyz="{5}"/><limit lower="-1" upper="1" effort="100" velocity="1"/></joint>')  # fmt: skip
    parts = [link.format(n) for n in ("base", "l1", "l2", "l3", "tool")]
    parts += [joint.format("j1", "revolute", "base", "l1", "0 0 0.1", "0 0 1"),
              joint.format("j2", "prismatic", "l1", "l2", "0.2 0 0", "1 0 0"),
              joint.format("j3", "revolute", "l2", "l3", "0 0 0.1", "0 1 0"),
              '<joint name="t" type="fixed"><parent link="l3"/><child link="tool"/><origin xyz="0.1 0 0"/></joint>']  # fmt: skip
    urdf.write_text(f'<robot name="rpr">{"".join(parts)}</robot>')
    robot = Robot.load(urdf, tool_frame="tool", axes="xz")
    kinematics = robot.task_kinematics
    q = np.array([0.3, 0.2, -0.4])
    state = kinematics.arm_state(q, kinematics.model.createData())
    assert np.allclose(state.joint_axes()[:, 1], 0.0)
    joint_id = kinematics.model.njoints - 1
    local = np.array([0.1, 0.02, 0.0])
    point = _point(robot, joint_id, local, q)

    def jacobian_at(qq):
        moved = kinematics.arm_state(qq, kinematics.model.createData())
        return moved.point_jacobian(joint_id, _point(robot, joint_id, local, qq))

    expected = [(jacobian_at(q + STEP * e) - jacobian_at(q - STEP * e)) / (2 * STEP)
                for e in np.eye(3)]  # fmt: skip
    np.testing.assert_allclose(state.point_jacobian_derivatives(joint_id, point),
                               np.stack(expected), atol=1e-7)  # fmt: skip
    _second_derivatives_check(robot, q)


def _tool_derivatives(robot, q: np.ndarray) -> np.ndarray:
    """Pinocchio's ∂J/∂q_k of the tool frame's position rows, (n, 3, n), as J̇ along each unit
    velocity (n passes, none of nnac's chain rule)."""
    kinematics = robot.task_kinematics
    model = kinematics.model
    return derivatives_by_velocity(model, model.createData(), kinematics.tool_frame_id, q)[:, :3]


def _second_derivatives_check(robot, q: np.ndarray) -> None:
    """point_second_derivatives of the tool point against central differences of Pinocchio's
    ∂J/∂q: (n, n, 3, n), entry [i, j] = ∂²J/∂q_i∂q_j."""
    state = robot.task_kinematics.arm_state(q, robot.task_kinematics.model.createData())
    position = state.frame_jacobian()[:3]
    second = point_second_derivatives(state.joint_axes(), position, state.ancestry)
    assert second.shape == (robot.n, robot.n, 3, robot.n)
    expected = [(_tool_derivatives(robot, q + STEP * e) - _tool_derivatives(robot, q - STEP * e))
                / (2 * STEP) for e in np.eye(robot.n)]  # fmt: skip
    np.testing.assert_allclose(second, np.stack(expected), atol=1e-8)
    np.testing.assert_allclose(second, second.transpose(1, 0, 2, 3), rtol=0, atol=1e-14)
    assert np.abs(second).max() > 0.1  # the check sees something


@pytest.mark.parametrize("name", ["panda", "ur5", "random7"])
def test_second_derivatives_of_the_tool_jacobian_agree_with_pinocchios_first(name):
    robot = _arms()[name]
    _second_derivatives_check(robot, _posture(robot))


@pytest.mark.parametrize("orientation", ["none", "full", "axis"])
def test_the_tasks_pass_and_a_pass_of_its_own_give_the_same_state(orientation):
    robot = (
        load_robot("panda")
        if orientation == "none"
        else Robot.load("panda", orientation=orientation)
    )
    kinematics = robot.task_kinematics
    q = _posture(robot)
    x, jacobian, derivatives = kinematics.kinematics_and_derivatives(q)
    after = kinematics.state_after_pass(q, x, jacobian, derivatives)
    own = kinematics.arm_state(q, kinematics.model.createData())
    np.testing.assert_array_equal(own.x, x)
    np.testing.assert_array_equal(own.jacobian, jacobian)
    np.testing.assert_allclose(own.derivatives, derivatives, atol=1e-14)
    for joint in range(1, kinematics.model.njoints):
        np.testing.assert_allclose(
            after.data.oMi[joint].translation, own.data.oMi[joint].translation
        )
    np.testing.assert_allclose(after.point_jacobian(4, own.data.oMi[4].translation),
                               own.point_jacobian(4, own.data.oMi[4].translation), atol=1e-14)  # fmt: skip
    np.testing.assert_allclose(own.frame_jacobian()[: robot.m if orientation == "none" else 3],
                               jacobian[: robot.m if orientation == "none" else 3])  # fmt: skip
