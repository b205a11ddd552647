"""Strategy 2: the aligned null space, the exact J_h, and the closed loop against the paper's claims.

Reference figures (an independent implementation, default scenario): mean Ω 1.14 with strategy 2
against 1.54 with strategy 1 (about 26 % lower).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from conftest import load_robot, random_arm, random_configuration

from nnac import ConfigurationError, Robot
from nnac.setup.presets import scenario_for
from nnac.setup.scenario import default_scenario
from nnac.tasks.augmented import AugmentedTask, NullSpace, criterion_h, h_jacobian
from nnac.tasks.cartesian import CartesianTask
from nnac.tasks.criteria import JointDisplacement, LimitGuard, RedundancyCriterion, RestPosture
from nnac.trajectories import Circle, ConstantOrientation, MinimumJerkLine, PoseTrajectory


def test_null_space_is_orthonormal_and_annihilated_by_j(rng):
    panda = load_robot("panda")
    jacobian = panda.jacobian(random_configuration(panda, rng))
    null_space = NullSpace(jacobian)
    basis = null_space.basis
    assert basis.shape == (7, 4)
    np.testing.assert_allclose(jacobian @ basis, 0.0, atol=1e-12)
    np.testing.assert_allclose(basis.T @ basis, np.eye(4), atol=1e-12)
    np.testing.assert_allclose(null_space.pseudo_inverse, np.linalg.pinv(jacobian), atol=1e-12)


def _cofactor_null_vector(jacobian):
    """The null vector c of an (n − 1, n) J by cofactors: c_i = (−1)^(n−1+i) det(J without column
    i), so that det([J; vᵀ]) = v·c for every v (no SVD involved)."""
    m, n = jacobian.shape
    return np.array([(-1) ** (m + i) * np.linalg.det(np.delete(jacobian, i, axis=1))
                     for i in range(n)])  # fmt: skip


@pytest.mark.parametrize("arm", ["planar3r", "panda:pose", "random:4"])
def test_a_first_one_dimensional_null_space_has_the_stated_orientation(arm, rng):
    """The first basis of a 1-D null space makes det([J; Nᵀ]) > 0, whichever sign the SVD gave;
    so a run's first h = Nᵀ∇Ω has one sign for one q0. Checked against the cofactor vector."""
    name, _, variant = arm.partition(":")
    if name == "random":
        robot = random_arm(2, int(variant))
    else:
        robot = Robot.load(name, orientation="full") if variant == "pose" else load_robot(name)
    assert robot.n - robot.m == 1
    criterion = RestPosture(np.linspace(-0.4, 0.6, robot.n), np.linspace(1.0, 2.0, robot.n))
    task = AugmentedTask(CartesianTask(robot, _hold(robot)), criterion)
    svd_flipped = 0
    for _ in range(12):
        q = random_configuration(robot, rng, spread=3.0)
        jacobian = robot.jacobian(q)
        if np.linalg.svd(jacobian, compute_uv=False)[-1] < 1e-3:
            continue  # near a singularity the cofactors say little
        cofactors = _cofactor_null_vector(jacobian)
        expected = cofactors / np.linalg.norm(cofactors)
        svd_flipped += np.linalg.svd(jacobian)[2][-1] @ cofactors < 0
        np.testing.assert_allclose(NullSpace(jacobian).basis[:, 0], expected, atol=1e-9)
        task.reset(q)
        x_e, _ = task.measure(q)  # the run's first step
        np.testing.assert_allclose(x_e[robot.m :], [expected @ criterion.gradient(q)], atol=1e-9)
        np.testing.assert_allclose(task.log_vector[:1], [expected @ criterion.gradient(q)],
                                   atol=1e-9)  # fmt: skip
    assert svd_flipped > 0  # the raw SVD gave the other sign somewhere: the rule was exercised


def _hold(robot):
    """A trajectory of the task's dimension that holds x(0) (any will do for a task's measure)."""
    start = robot.position(np.zeros(robot.n))
    if robot.orientation == "full":
        return PoseTrajectory(MinimumJerkLine(start[:3], start[:3], 1.0),
                              ConstantOrientation(start[3:]))  # fmt: skip
    return MinimumJerkLine(start, start, 1.0)


def test_alignment_undoes_the_svds_sign_and_rotation(rng):
    panda = load_robot("panda")
    jacobian = panda.jacobian(random_configuration(panda, rng))
    reference = NullSpace(jacobian).basis
    rotation, _ = np.linalg.qr(rng.normal(size=(4, 4)))
    aligned = NullSpace(jacobian, previous=reference @ rotation).basis
    np.testing.assert_allclose(aligned, reference @ rotation, atol=1e-12)
    planar = load_robot("planar3r")
    j3 = planar.jacobian(np.array([0.3, 0.9, 0.9]))
    n = NullSpace(j3).basis
    np.testing.assert_allclose(NullSpace(j3, previous=-n).basis, -n, atol=1e-15)


def _aligned_h(robot, criterion, q, reference_basis):
    return criterion_h(criterion, NullSpace(robot.jacobian(q), reference_basis).basis, q)


@pytest.mark.parametrize(
    ("name", "criterion"),
    [("planar3r", JointDisplacement()), ("panda", JointDisplacement()),
     ("panda", RestPosture(np.linspace(-0.5, 0.5, 7), np.linspace(1, 2, 7))),
     # pose tasks: the angular rows' ∂J/∂q enter J_h too
     ("panda:pose", RestPosture(np.linspace(-0.5, 0.5, 7), np.linspace(1, 2, 7))),
     ("xarm7:pose", RestPosture(np.linspace(-0.5, 0.5, 7), np.linspace(1, 2, 7))),
     # the axis task: its chart rows' ∂J/∂q are built from the angular rows'
     ("panda:pose5", RestPosture(np.linspace(-0.5, 0.5, 7), np.linspace(1, 2, 7))),
     ("ur5:pose5", RestPosture(np.linspace(-0.5, 0.5, 6), np.linspace(1, 2, 6)))],
)  # fmt: skip
def test_h_jacobian_matches_central_differences_with_aligned_bases(name, criterion, rng):
    name, _, task = name.partition(":")
    orientation = {"pose": "full", "pose5": "axis"}.get(task)
    robot = Robot.load(name, orientation=orientation) if orientation else load_robot(name)
    assert robot.m == {"pose": 6, "pose5": 5}.get(task, robot.m)
    step = 1e-6
    for _ in range(5):
        q = random_configuration(robot, rng)
        if task == "pose5":  # inside the axis rows' chart (60° about the start posture's axis)
            q = robot.start_posture + 0.3 * rng.normal(size=robot.n)
        null_space = NullSpace(robot.jacobian(q))
        exact = h_jacobian(criterion, null_space, robot.jacobian_derivatives(q), q)
        numeric = np.empty_like(exact)
        for k in range(robot.n):
            dq = np.zeros(robot.n)
            dq[k] = step
            plus = _aligned_h(robot, criterion, q + dq, null_space.basis)
            minus = _aligned_h(robot, criterion, q - dq, null_space.basis)
            numeric[:, k] = (plus - minus) / (2 * step)
        assert np.linalg.norm(exact - numeric) <= 1e-6 * np.linalg.norm(numeric)


def test_h_moves_by_j_h_dq_along_a_smooth_panda_path(rng):
    """Four null-space directions (7 joints, 3 rows): only the Procrustes alignment keeps the SVD's
    arbitrary rotation of N out of h from one step to the next."""
    robot = load_robot("panda")
    q0 = robot.start_posture
    circle = Circle.starting_at(robot.position(q0), 0.1, 5.0)
    task = AugmentedTask(CartesianTask(robot, circle), RestPosture(np.zeros(robot.n)))
    frequencies, phases = rng.uniform(0.5, 2.0, robot.n), rng.uniform(0.0, 6.0, robot.n)
    times = np.arange(0.0, 1.0, 1e-3)[:, None]
    path = q0 + 0.3 * (np.sin(frequencies * times + phases) - np.sin(phases))
    task.reset(path[0])
    h, j_h = [], []
    for q in path:
        x_e, j_e = task.measure(q)
        h.append(x_e[3:])
        j_h.append(j_e[3:])
    h, j_h = np.array(h), np.array(j_h)
    step = np.diff(h, axis=0)
    # the trapezoid rule on dh = J_h dq: second order in the step, here ~1e-10
    predicted = 0.5 * np.einsum("kij,kj->ki", j_h[:-1] + j_h[1:], np.diff(path, axis=0))
    assert np.abs(step - predicted).max() < 1e-7
    assert np.linalg.norm(step, axis=1).max() < 0.01


def test_ignoring_dn_dq_would_be_wrong(rng):
    # The test above can fail: Nᵀ∇²Ω alone (∂N/∂q taken as zero) is far from the differences.
    robot = load_robot("planar3r")
    q = random_configuration(robot, rng)
    null_space = NullSpace(robot.jacobian(q))
    exact = h_jacobian(JointDisplacement(), null_space, robot.jacobian_derivatives(q), q)
    naive = null_space.basis.T @ np.eye(3)
    assert np.linalg.norm(exact - naive) > 1e-2 * np.linalg.norm(exact)


@pytest.fixture(scope="module")
def logs():
    base = default_scenario()
    return base.run(), base.with_strategy("augmented").run()


def test_augmented_strategy_tracks_and_drives_h_to_zero(logs):
    _, augmented = logs
    assert augmented.rms_error(5.0) <= 6e-3
    assert abs(augmented.h[-1, 0]) <= 5e-3
    assert augmented.x.shape[1] == 2 and augmented.h.shape == (augmented.t.size, 1)


def test_augmented_strategy_lowers_the_mean_of_omega_by_20_percent(logs):
    cartesian, augmented = logs
    assert augmented.omega.mean() <= 0.8 * cartesian.omega.mean()
    np.testing.assert_allclose(augmented.task_values["criterion"], augmented.omega, rtol=1e-12)


def test_h_is_continuous_on_every_logged_step(logs):
    _, augmented = logs
    robot = load_robot("planar3r")
    task = AugmentedTask(CartesianTask(robot, Circle([0.3, 0.8], 0.1, 5.0)), JointDisplacement())
    jumps = np.abs(np.diff(augmented.h[:, 0]))
    # the most h can move in one step is |J_h q̇| dt, up to the change of q̇ within the step
    rates = []
    for k in range(0, augmented.t.size - 1, 50):
        task.reset(augmented.q[k])
        _, j_e = task.measure(augmented.q[k])
        rates.append(abs(j_e[2] @ augmented.qd[k]))
    dt = augmented.t[1] - augmented.t[0]
    assert jumps.max() <= 2.0 * max(rates) * dt
    assert jumps.max() < 0.05 * np.abs(augmented.h).max()


def test_singular_start_is_refused():
    scenario = replace(default_scenario().with_strategy("augmented"), q0=np.zeros(3), duration=0.1,
                       trajectory={"kind": "circle", "radius": 0.1, "period": 5.0, "centre": [0.9, 0.0]})  # fmt: skip
    with pytest.raises(
        ConfigurationError,
        match=r"q0: J is singular at the start q0 = \[0.0, 0.0, 0.0\].*null space is not of dimension 1",
    ):
        scenario.run()


def test_criterion_for_another_robot_is_refused():
    scenario = replace(default_scenario(), duration=0.1).with_strategy(
        "augmented", criterion="rest_posture", rest=[0.0] * 7
    )
    with pytest.raises(
        ConfigurationError, match=r"RestPosture: is defined for 7 joints but the robot has 3"
    ):
        scenario.run()


def test_non_redundant_task_is_refused(tmp_path):
    from nnac import Robot
    from nnac.model.catalog import resolve

    arm = Robot(
        resolve("planar3r").urdf, tool_frame="tool", axes="xz", locked_joints={"joint3": 0.0}
    )
    with pytest.raises(ConfigurationError, match=r"there is no redundancy to resolve"):
        AugmentedTask(CartesianTask(arm, Circle([0.5, 0.3], 0.1, 5.0)), JointDisplacement())


@pytest.fixture(scope="module")
def panda_logs():
    from nnac.setup.presets import scenario_for

    scenario = scenario_for("panda")
    return scenario.with_strategy("cartesian").run(), scenario.with_strategy("augmented").run()


def _rest_omega(log, weights):
    return 0.5 * np.sum(weights * (log.q - log.q[0]) ** 2, axis=1)


def test_panda_strategy_2_keeps_the_rest_posture_criterion_bounded_and_tracks(panda_logs):
    cartesian, augmented = panda_logs
    # the criterion is the rest posture at the start posture, each joint weighed by √(M_jj/max M)
    from conftest import load_robot

    diagonal = np.diag(load_robot("panda").mass_matrix(augmented.q[0]))
    weights = np.sqrt(diagonal / diagonal.max())
    np.testing.assert_allclose(augmented.metadata["task"]["criterion"]["weights"], weights)
    np.testing.assert_allclose(
        augmented.task_values["criterion"], _rest_omega(augmented, weights), rtol=1e-12
    )
    assert augmented.status == "complete" and not augmented.saturated.any()
    assert _rest_omega(augmented, weights).max() < 1.0
    assert augmented.rms_error(5.0) <= 10e-3
    # h is driven to zero: at the end it is a small share of what strategy 1's joints give it
    from nnac.setup.presets import scenario_for

    task = scenario_for("panda").with_strategy("augmented").prepare().task
    task.reset(cartesian.q[0])
    wandering = np.array([task.measure(q)[0][3:] for q in cartesian.q[::10]]) / task.scale
    assert np.abs(augmented.h[-1]).max() <= 0.01 * np.abs(wandering).max()
    # strategy 1 lets the redundant joints fall into their limits: Ω ends far above strategy 2's
    assert _rest_omega(cartesian, weights)[-1] > 30 * _rest_omega(augmented, weights).max()
    assert cartesian.stopped[cartesian.t >= 15.0].mean() > 0.2 and not augmented.stopped.any()


def test_a_singular_j_mid_run_is_named_and_the_log_kept(planar3r):
    from nnac import SimulationDivergedError
    from nnac.control.controllers import NeuralAdaptiveController
    from nnac.sim.simulation import simulate

    task = AugmentedTask(CartesianTask(planar3r, Circle([0.3, 0.8], 0.1, 5.0)), JointDisplacement())
    task.reset(np.array([0.3, 0.9, 0.9]))
    with pytest.raises(ConfigurationError, match=r"J became singular at q = \[0.0, 0.0, 0.0\]"):
        task.measure(np.zeros(3))  # stretched out: rank 1

    class SingularAfter(AugmentedTask):
        calls = 0

        def measure(self, q):
            self.calls += 1
            return super().measure(np.zeros(3) if self.calls > 50 else q)

    q0 = np.array([0.3, 0.9, 0.9])
    circle = Circle.starting_at(planar3r.position(q0), 0.2, 5.0)
    failing = SingularAfter(CartesianTask(planar3r, circle), JointDisplacement())
    with pytest.raises(SimulationDivergedError, match=r"J became singular") as info:
        simulate(failing, NeuralAdaptiveController(), q0, duration=1.0)
    assert info.value.log.t.size >= 40 and info.value.log.status == "diverged"


def test_per_row_gains_of_an_augmented_task_list_its_tool_rows(planar3r):
    from nnac.control.controllers import NeuralAdaptiveController, NeuralGains

    task = AugmentedTask(CartesianTask(planar3r, Circle([0.3, 0.8], 0.1, 5.0)), JointDisplacement())
    gains = NeuralGains(kv=(20.0, 15.0), lam=(10.0, 8.0), h_kv=3.0, h_lam=4.0)
    controller = NeuralAdaptiveController(gains)
    controller.reset(task, 1e-3)
    np.testing.assert_array_equal(controller.kv, [20.0, 15.0, 3.0])
    np.testing.assert_array_equal(controller.lam, [10.0, 8.0, 4.0])
    with pytest.raises(ConfigurationError, match=r"kv: has 3 rows but there are 2 tool rows"):
        NeuralAdaptiveController(NeuralGains(kv=(20.0, 15.0, 1.0))).reset(task, 1e-3)
    with pytest.raises(ConfigurationError, match=r"h_kv: has 2 rows but there are 1 h rows"):
        NeuralAdaptiveController(NeuralGains(h_kv=(3.0, 1.0))).reset(task, 1e-3)


class _CountedRest(RestPosture):
    """The rest posture with its own Hessian hidden and its calls counted."""

    hessian = RedundancyCriterion.hessian  # the base class's central differences

    def __init__(self, rest, weights):
        super().__init__(rest, weights)
        self.calls = {"gradient": 0, "hessian": 0}

    def gradient(self, q):
        self.calls["gradient"] += 1
        return super().gradient(q)


def _panda_tasks(criterion):
    panda = load_robot("panda")
    cartesian = CartesianTask(
        panda, Circle.starting_at(panda.position(panda.start_posture), 0.1, 5)
    )
    return panda, AugmentedTask(cartesian, criterion)


def test_a_criterion_without_a_hessian_costs_two_gradient_calls_per_null_space_direction(rng):
    panda = load_robot("panda")
    counted = _CountedRest(panda.start_posture + 0.2, np.linspace(1.0, 2.0, panda.n))
    _, task = _panda_tasks(counted)
    assert not counted.exact_hessian and task.redundancy == 4
    task.reset(panda.start_posture)
    for _ in range(5):
        before = dict(counted.calls)
        task.measure(panda.start_posture + 0.05 * rng.normal(size=panda.n))
        assert counted.calls["gradient"] - before["gradient"] == 1 + 2 * task.redundancy
        assert counted.calls["hessian"] == before["hessian"]  # no full Hessian, 2n calls


def test_the_null_space_route_gives_the_j_e_of_the_exact_hessian(rng):
    panda = load_robot("panda")
    rest, weights = panda.start_posture + 0.2, np.linspace(1.0, 2.0, panda.n)
    _, exact = _panda_tasks(RestPosture(rest, weights))
    _, projected = _panda_tasks(_CountedRest(rest, weights))
    q = panda.start_posture.copy()
    exact.reset(q)
    projected.reset(q)
    for _ in range(20):  # the first step on numpy's path, the later ones compiled
        q = q + 0.02 * rng.normal(size=panda.n)
        (x_a, j_a), (x_b, j_b) = exact.measure(q), projected.measure(q)
        np.testing.assert_allclose(x_b, x_a, rtol=0, atol=1e-12)
        np.testing.assert_allclose(j_b, j_a, rtol=0, atol=1e-7 * np.abs(j_a).max())


def test_hessian_along_is_the_hessian_times_the_directions(rng):
    panda = load_robot("panda")
    rest, weights = panda.start_posture + 0.2, np.linspace(1.0, 2.0, panda.n)
    directions = np.linalg.qr(rng.normal(size=(panda.n, 3)))[0]
    near_limit = panda.upper_limits - 0.05 * (panda.upper_limits - panda.lower_limits)
    guards = (panda.lower_limits, panda.upper_limits, panda.start_posture, 0.3)
    pairs = [
        (RestPosture(rest, weights), _CountedRest(rest, weights)),
        (
            LimitGuard(RestPosture(rest, weights), *guards),
            LimitGuard(_CountedRest(rest, weights), *guards),
        ),
    ]
    for exact, differenced in pairs:
        assert exact.exact_hessian and not differenced.exact_hessian
        for q in (panda.start_posture, near_limit):
            expected = exact.hessian(q) @ directions  # the analytic Hessian, guard included
            np.testing.assert_allclose(exact.hessian_along(q, directions), expected, atol=1e-12)
            np.testing.assert_allclose(differenced.hessian_along(q, directions), expected,
                                       atol=1e-6)  # fmt: skip


def test_a_run_says_what_a_criterion_without_a_hessian_costs():
    panda_scenario = scenario_for("panda")
    panda = load_robot("panda")
    counted = _CountedRest(panda.start_posture, np.ones(panda.n))
    notes = panda_scenario.prepare(criterion=counted).notes
    assert any("_CountedRest has no hessian(q)" in note and "8 gradient calls a step" in note
               for note in notes)  # fmt: skip
    assert not any("no hessian(q)" in note for note in panda_scenario.prepare().notes)
