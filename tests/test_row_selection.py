"""Task rows picked without fancy indexing: the same rows, in the same order, as arrays of their own."""

from __future__ import annotations

import itertools

import numpy as np
import pinocchio as pin
import pytest
from conftest import random_configuration

from nnac import Robot
from nnac.model.row_selection import RowSelection

_EVERY_ORDER = [rows for count in (1, 2, 3) for rows in itertools.permutations(range(6), count)]
_EVERY_ORDER += [(0, 1, 2, 3, 4, 5), (0, 2, 4), (5, 3, 1), (0, 1, 2, 4, 3, 5)]


@pytest.mark.parametrize("rows", _EVERY_ORDER, ids=str)
def test_a_selection_gives_the_rows_fancy_indexing_gives(rows, rng):
    matrix = rng.normal(size=(6, 4))
    tensor = rng.normal(size=(4, 6, 4))
    selection = RowSelection(rows)
    picked, picked_tensor = selection.take(matrix), selection.take(tensor, axis=1)
    expected, expected_tensor = matrix[list(rows)], tensor[:, list(rows), :]  # copies
    for array in (picked, picked_tensor):
        assert array.flags.c_contiguous and array.flags.owndata
    matrix[:], tensor[:] = 0.0, 0.0  # the sources overwritten, as Pinocchio's data is next call
    np.testing.assert_array_equal(picked, expected)
    np.testing.assert_array_equal(picked_tensor, expected_tensor)
    np.testing.assert_array_equal(selection.indices, rows)
    assert selection.first(1).rows == rows[:1]


@pytest.mark.parametrize("axes", ["x", "z", "xz", "zx", "yx", "xyz", "zyx", "yxz", "xzy", "zxy"])
def test_a_task_along_axes_in_any_order_gives_the_tool_rows_in_that_order(axes, rng):
    """x and J against Pinocchio's tool frame read directly: rows in the order ``axes`` names."""
    robot = Robot.load("panda", axes=axes)
    rows = ["xyz".index(axis) for axis in axes]
    model, data = robot.model, robot.model.createData()
    q = random_configuration(robot, rng)
    pin.framesForwardKinematics(model, data, q)
    frame = robot.tool_frame_id
    jacobian = pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)
    x, J = robot.kinematics(q)
    np.testing.assert_allclose(x, data.oMf[frame].translation[rows], rtol=0, atol=1e-12)
    np.testing.assert_allclose(J, jacobian[rows], rtol=0, atol=1e-12)
    qd = rng.normal(size=robot.n)
    pin.computeJointJacobiansTimeVariation(model, data, q, qd)
    pin.updateFramePlacements(model, data)
    dj = pin.getFrameJacobianTimeVariation(model, data, frame, pin.LOCAL_WORLD_ALIGNED)
    np.testing.assert_allclose(robot.jacobian_time_derivative(q, qd), dj[rows], atol=1e-12)
    derivatives = robot.jacobian_derivatives(q)
    assert derivatives.shape == (robot.n, len(axes), robot.n)
    step = 1e-6
    for k in range(robot.n):  # ∂J/∂q_k against central differences of the rows
        dq = np.zeros(robot.n)
        dq[k] = step
        numeric = (robot.jacobian(q + dq) - robot.jacobian(q - dq)) / (2 * step)
        np.testing.assert_allclose(derivatives[k], numeric, atol=1e-6)
