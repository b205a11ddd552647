"""The compiled null-space step of strategy 2 against numpy's SVD and the reference NullSpace path."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import load_robot, random_configuration

from nnac import ConfigurationError
from nnac.tasks.augmented import SINGULAR_TOLERANCE, AugmentedTask, NullSpace, h_jacobian
from nnac.tasks.cartesian import CartesianTask
from nnac.tasks.criteria import JointDisplacement, RestPosture
from nnac.tasks.null_space_kernel import (
    ALIGNED,
    DEGENERATE,
    SINGULAR,
    aligned_rows,
    row_space,
    symmetric_eigen,
)
from nnac.trajectories import Circle


@pytest.mark.parametrize(("m", "n"), [(1, 3), (2, 3), (3, 7), (5, 7), (6, 6), (6, 9)])
def test_row_space_is_an_svd_of_j(m, n, rng):
    jacobian = rng.normal(size=(m, n)) * np.logspace(0, -3, m)[:, None]  # spread singular values
    u, sigma, v = row_space(jacobian)
    np.testing.assert_allclose(v @ np.diag(sigma) @ u.T, jacobian, atol=1e-13)
    np.testing.assert_allclose(u.T @ u, np.eye(m), atol=1e-13)
    np.testing.assert_allclose(v.T @ v, np.eye(m), atol=1e-13)
    reference = np.linalg.svd(jacobian, compute_uv=False)
    np.testing.assert_allclose(np.sort(sigma)[::-1], reference, rtol=1e-12)


def test_symmetric_eigen_decomposes(rng):
    for r in (2, 3, 6):
        a = rng.normal(size=(r, r))
        matrix = a @ a.T + 0.1 * np.eye(r)
        values, vectors = symmetric_eigen(matrix)
        np.testing.assert_allclose(vectors @ np.diag(values) @ vectors.T, matrix, atol=1e-12)
        np.testing.assert_allclose(vectors.T @ vectors, np.eye(r), atol=1e-13)
        np.testing.assert_allclose(np.sort(values), np.linalg.eigvalsh(matrix), rtol=1e-12)


@pytest.mark.parametrize(("name", "criterion"), [
    ("planar3r", JointDisplacement()),
    ("panda", RestPosture(np.linspace(-0.5, 0.5, 7), np.linspace(1, 2, 7))),
    ("ur5", JointDisplacement()),
    ("xarm7:pose5", RestPosture(np.linspace(-0.5, 0.5, 7), np.linspace(1, 2, 7))),
])  # fmt: skip
def test_aligned_rows_equal_the_two_svd_path(name, criterion, rng):
    """Basis, h and J_h equal NullSpace's Procrustes alignment and h_jacobian, for a previous basis
    rotated arbitrarily within the null space of a nearby posture."""
    name, _, task = name.partition(":")
    robot = load_robot(name) if not task else _pose_robot(name, task)
    for _ in range(5):
        q = random_configuration(robot, rng, spread=1.0)
        near = q + 0.02 * rng.normal(size=robot.n)
        previous = NullSpace(robot.jacobian(near)).basis
        r = previous.shape[1]
        previous = previous @ np.linalg.qr(rng.normal(size=(r, r)))[0]
        jacobian, derivatives = robot.jacobian(q), robot.jacobian_derivatives(q)
        gradient, hessian = criterion.gradient(q), criterion.hessian(q)
        status, basis, h, j_h = aligned_rows(jacobian, derivatives, gradient, hessian, previous,
                                             SINGULAR_TOLERANCE)  # fmt: skip
        assert status == ALIGNED
        reference = NullSpace(jacobian, previous, q)
        np.testing.assert_allclose(basis, reference.basis, atol=1e-12)
        np.testing.assert_allclose(h, reference.basis.T @ gradient, atol=1e-12)
        expected = h_jacobian(criterion, reference, derivatives, q)
        np.testing.assert_allclose(j_h, expected, atol=1e-10 * max(1.0, np.abs(expected).max()))


def _pose_robot(name, task):
    from nnac import Robot

    return Robot.load(name, orientation={"pose": "full", "pose5": "axis"}[task])


def test_singular_and_turned_null_spaces_are_declined():
    jacobian = np.array([[1.0, 0.0, 0.0], [2.0, 0.0, 0.0]])  # rank 1
    zeros = np.zeros(3)
    status, *_ = aligned_rows(jacobian, np.zeros((3, 2, 3)), zeros, np.eye(3),
                              np.array([[0.0], [0.0], [1.0]]), SINGULAR_TOLERANCE)  # fmt: skip
    assert status == SINGULAR
    # null space of J is the z axis; a previous basis along x projects to nothing
    jacobian = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    status, *_ = aligned_rows(jacobian, np.zeros((3, 2, 3)), zeros, np.eye(3),
                              np.array([[1.0], [0.0], [0.0]]), SINGULAR_TOLERANCE)  # fmt: skip
    assert status == DEGENERATE


def test_augmented_task_compiled_steps_equal_the_reference_and_fall_back(rng):
    """Along a path, measure() equals the numpy path; a singular J mid-run still raises with its
    singular values (the compiled path declines, the reference raises)."""
    robot = load_robot("panda")
    criterion = RestPosture(np.linspace(-0.5, 0.5, 7), np.linspace(1, 2, 7))
    task = AugmentedTask(CartesianTask(robot, Circle(np.zeros(3), 0.1, 5.0)), criterion, 0.7)
    q = random_configuration(robot, rng, spread=1.0)
    task.reset(q)
    previous = None
    for _ in range(20):
        q = q + 0.01 * rng.normal(size=7)
        x_e, j_e = task.measure(q)
        reference = NullSpace(robot.jacobian(q), previous, q)
        previous = reference.basis
        h = reference.basis.T @ criterion.gradient(q)
        j_h = h_jacobian(criterion, reference, robot.jacobian_derivatives(q), q)
        np.testing.assert_allclose(x_e[3:], 0.7 * h, atol=1e-12)
        np.testing.assert_allclose(j_e[3:], 0.7 * j_h, atol=1e-10)
        np.testing.assert_allclose(task.log_vector[:-1], h, atol=1e-12)
    planar = load_robot("planar3r")
    task = AugmentedTask(CartesianTask(planar, Circle(np.zeros(2), 0.1, 5.0)), JointDisplacement())
    task.reset(np.array([0.3, 0.9, 0.9]))
    task.measure(np.array([0.3, 0.9, 0.9]))
    with pytest.raises(ConfigurationError, match="singular values"):
        task.measure(np.array([0.3, 0.0, 0.0]))  # stretched: J loses rank


def test_a_criterion_of_the_wrong_size_is_named_mid_run():
    class Short(JointDisplacement):
        def hessian(self, q):
            return np.eye(q.size - 1)

    robot = load_robot("planar3r")
    task = AugmentedTask(CartesianTask(robot, Circle(np.zeros(2), 0.1, 5.0)), Short())
    q = np.array([0.3, 0.9, 0.9])
    with pytest.raises(ConfigurationError, match=r"Short.*Hessian of shape \(2, 2\)"):
        task.measure(q)


@pytest.mark.parametrize("orientation", ["none", "full", "axis"])
@pytest.mark.parametrize("name", ["planar3r", "panda", "ur5", "xarm7"])
def test_one_pass_kinematics_equal_the_separate_calls(name, orientation, rng):
    from nnac import Robot

    if orientation != "none" and name == "planar3r":
        pytest.skip("a planar arm has no pose task")
    robot = Robot.load(name, orientation=orientation)
    for fallback in (False, True):
        if fallback:  # where no layout of the binding agrees
            robot.task_kinematics._hessians.layout = "n-pass"
        for _ in range(3):
            q = random_configuration(robot, rng)
            x, jacobian, derivatives = robot.kinematics_and_derivatives(q)
            expected_x, expected_j = robot.kinematics(q)
            np.testing.assert_allclose(x, expected_x, rtol=0, atol=1e-14)
            np.testing.assert_allclose(jacobian, expected_j, rtol=0, atol=1e-14)
            np.testing.assert_allclose(
                derivatives, robot.jacobian_derivatives(q), rtol=0, atol=1e-14
            )
