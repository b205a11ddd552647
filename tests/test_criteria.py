"""The criterion contract, over every shipped criterion and a user-written one."""

from __future__ import annotations

import itertools
import warnings

import numpy as np
import pytest
from conftest import load_robot

from nnac import ConfigurationError
from nnac.tasks.criteria import (
    JointDisplacement,
    JointLimits,
    LimitGuard,
    RedundancyCriterion,
    RestPosture,
)
from nnac.tasks.criteria.limit_guard import STIFFNESS


class ElbowUp(RedundancyCriterion):
    """A user's criterion in a few lines (the README's example): keep joint 2 near 1 rad."""

    def value(self, q):
        return 0.5 * (q[1] - 1.0) ** 2 + 0.25 * np.sum(np.cos(q))

    def gradient(self, q):
        g = -0.25 * np.sin(q)
        g[1] += q[1] - 1.0
        return g


def criteria_for(n: int):
    rng = np.random.default_rng(3)
    return [
        JointDisplacement(),
        RestPosture(rng.uniform(-1, 1, n), rng.uniform(0.5, 2.0, n)),
        JointLimits(-np.full(n, 2.5), np.full(n, 2.0)),
        # zones 1.08 rad wide at both ends of [-2, 1.6] (a joint without limits last): the random
        # postures below enter them
        LimitGuard(
            RestPosture(np.zeros(n), rng.uniform(0.5, 2.0, n)),
            [-2.0] * (n - 1) + [-np.inf],
            [1.6] * (n - 1) + [np.inf],
            np.zeros(n),
            0.3,
        ),
        ElbowUp(),  # uses the finite-difference Hessian of the base class
    ]


def _central(function, q, step=1e-6):
    out = []
    for k in range(q.size):
        dq = np.zeros_like(q)
        dq[k] = step
        out.append((np.asarray(function(q + dq)) - np.asarray(function(q - dq))) / (2 * step))
    return np.stack(out, axis=-1)


@pytest.mark.parametrize("criterion", criteria_for(7), ids=lambda c: type(c).__name__)
def test_gradient_and_hessian_match_finite_differences(criterion, rng):
    for _ in range(10):
        q = rng.uniform(-1.5, 1.5, 7)
        gradient = criterion.gradient(q)
        np.testing.assert_allclose(gradient, _central(criterion.value, q), rtol=1e-6, atol=1e-8)
        hessian = criterion.hessian(q)
        np.testing.assert_allclose(hessian, _central(criterion.gradient, q), rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(hessian, hessian.T, atol=1e-9)
        criterion.check(q)


@pytest.mark.parametrize("criterion", criteria_for(7)[:4], ids=lambda c: type(c).__name__)
def test_shipped_criteria_are_convex(criterion, rng):
    for _ in range(10):
        q = rng.uniform(-1.5, 1.5, 7)
        assert np.linalg.eigvalsh(criterion.hessian(q)).min() > 0


def test_joint_displacement_is_the_papers():
    q = np.array([0.3, -0.9, 0.9])
    assert JointDisplacement().value(q) == pytest.approx(0.5 * (0.09 + 0.81 + 0.81))
    np.testing.assert_array_equal(JointDisplacement().gradient(q), q)


def test_joint_limits_barrier_is_zero_mid_range_and_grows_to_the_limits():
    criterion = JointLimits.from_robot(load_robot("panda"))
    middle = 0.5 * (criterion.lower + criterion.upper)
    assert criterion.value(middle) == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(criterion.gradient(middle), 0.0, atol=1e-12)
    values = []
    for fraction in (0.5, 0.9, 0.99, 0.999):
        q = middle.copy()
        q[3] = criterion.lower[3] + (1 - fraction) * (middle[3] - criterion.lower[3])
        values.append(criterion.value(q))
    assert all(a < b for a, b in itertools.pairwise(values)) and values[-1] > 10
    outside = middle.copy()
    outside[0] = criterion.upper[0] + 0.1
    assert criterion.value(outside) == np.inf
    assert np.all(np.isnan(criterion.gradient(outside)))


def test_joint_limits_ignores_unbounded_joints():
    criterion = JointLimits([-1.0, -np.inf], [1.0, np.inf])
    assert criterion.gradient(np.array([0.5, 100.0]))[1] == 0.0


@pytest.mark.parametrize(
    ("build", "message"),
    [
        (lambda: RestPosture([0.0, np.nan]), r"RestPosture.rest: has a non-finite entry"),
        (lambda: RestPosture([0.0, 0.0], [1.0, 0.0]), r"RestPosture.weights: must all be > 0"),
        (
            lambda: RestPosture([0.0, 0.0], [1.0, 1.0, 1.0]),
            r"RestPosture.weights: expected shape \(2,\), got \(3,\)",
        ),
        (lambda: JointLimits([1.0], [0.0]), r"every lower limit must be below its upper one"),
    ],
)
def test_bad_criterion_parameters(build, message):
    with pytest.raises(ConfigurationError, match=message):
        build()


def test_check_names_wrong_size_shape_and_non_finite_gradients():
    class WrongShape(RedundancyCriterion):
        def value(self, q):
            return 0.0

        def gradient(self, q):
            return np.zeros(q.size + 1)

    class NotFinite(RedundancyCriterion):
        def value(self, q):
            return 0.0

        def gradient(self, q):
            return np.full(q.size, np.inf)

    q = np.zeros(3)
    with pytest.raises(
        ConfigurationError, match=r"RestPosture: is defined for 7 joints but the robot has 3"
    ):
        RestPosture(np.zeros(7)).check(q)
    with pytest.raises(
        ConfigurationError, match=r"WrongShape: gradient has shape \(4,\), expected \(3,\)"
    ):
        WrongShape().check(q)
    with pytest.raises(ConfigurationError, match=r"NotFinite: gradient is not finite at q"):
        NotFinite().check(q)


@pytest.mark.parametrize("criterion", criteria_for(7)[:4], ids=lambda c: type(c).__name__)
def test_shipped_criteria_rebuild_from_their_description(criterion, rng):
    from nnac.tasks.criteria import from_dict

    rebuilt = from_dict(criterion.to_dict())
    q = rng.uniform(-1.5, 1.5, 7)
    assert rebuilt.value(q) == pytest.approx(criterion.value(q), rel=1e-12)
    with pytest.raises(ConfigurationError, match=r"cannot rebuild criterion 'ElbowUp'"):
        from_dict(ElbowUp().to_dict())


@pytest.mark.parametrize("criterion", criteria_for(7), ids=lambda c: type(c).__name__)
def test_values_along_a_run_are_each_rows_value(criterion, rng):
    """values(qs) is value(q) row by row, including rows outside a barrier's range (+inf) and a
    joint without limits."""
    qs = rng.uniform(-2.4, 1.9, size=(50, 7))
    qs[3, 2], qs[7, 0] = 2.2, -3.0  # outside JointLimits' range: Ω = +inf there
    expected = np.array([criterion.value(q) for q in qs])
    np.testing.assert_allclose(criterion.values(qs), expected, rtol=1e-13, atol=0)
    assert criterion.values(qs).shape == (50,)
    if isinstance(criterion, JointLimits):
        assert np.isinf(expected[3]) and np.isinf(expected[7])
        partly = JointLimits([-1.0, -np.inf, -2.0], [1.0, np.inf, 2.0])
        rows = rng.uniform(-0.9, 0.9, size=(20, 3)) * [1.0, 50.0, 1.0]
        # the docstring's formula, written out: joint 2 has no limits and takes no part
        span = np.array([2.0, 4.0])
        bounded = rows[:, [0, 2]]
        upper, lower = np.array([1.0, 2.0]), np.array([-1.0, -2.0])
        terms = span**2 / (4 * (upper - bounded) * (bounded - lower)) - 1.0
        np.testing.assert_allclose(partly.values(rows), terms.sum(axis=1) / 3, rtol=1e-13, atol=0)


@pytest.mark.parametrize("criterion", criteria_for(7), ids=lambda c: type(c).__name__)
def test_a_returned_hessian_is_the_callers_to_change(criterion, rng):
    q = rng.uniform(-1.0, 1.0, 7)
    first = criterion.hessian(q)
    expected = first.copy()
    first += 1.0
    np.testing.assert_array_equal(criterion.hessian(q), expected)


def _guard_for(robot, start, share=0.1):
    return LimitGuard(
        RestPosture(start, np.linspace(0.2, 1.0, robot.n)),
        robot.lower_limits, robot.upper_limits, start, share,
    )  # fmt: skip


def test_limit_guard_is_the_base_criterion_wherever_no_joint_is_in_a_zone(rng):
    """Each zone is its share of the joint's range wherever the start is, and outside every zone
    (mid-range, or a start far from the limits) the guard is the base criterion."""
    robot = load_robot("panda")
    low, high = robot.lower_limits, robot.upper_limits
    for _ in range(20):
        start = rng.uniform(low + 0.01 * (high - low), high - 0.01 * (high - low))
        guard = _guard_for(robot, start)
        np.testing.assert_allclose(guard.zones, 0.1 * (high - low), rtol=1e-15)
        for q in (start, 0.5 * (low + high)):
            outside = np.all(np.minimum(q - low, high - q) >= guard.zones)
            if outside:
                assert guard.value(q) == guard.base.value(q)
                np.testing.assert_array_equal(guard.gradient(q), guard.base.gradient(q))
                np.testing.assert_array_equal(guard.hessian(q), guard.base.hessian(q))


def test_a_start_near_a_limit_keeps_the_guards_whole_push():
    """The push that holds a joint off its stop, κ w a / 2 at the limit, does not shrink when the
    start is near that limit (a zone narrowed to stay short of a start 2 % of the range away kept
    a fifth of it, and random arms sat on their stops). Measured by central differences of the
    guard's value alone, against the cubic's closed form."""
    lower, upper, weights, share = np.array([-1.5, -2.0]), np.array([1.5, 2.0]), [1.0, 0.2], 0.1
    inside = 1e-4  # [rad] short of the upper limit of joint 2
    pushes = []
    for gap in (2.0, 0.08):  # the start mid-range, then 2 % of the range from the limit
        start = np.array([0.0, upper[1] - gap])
        guard = LimitGuard(RestPosture(start, weights), lower, upper, start, share)
        q = np.array([0.0, upper[1] - inside])

        def guard_part(q, guard=guard):
            return guard.value(q) - guard.base.value(q)

        pushes.append(_central(guard_part, q, step=1e-7)[1])
    zone = share * (upper[1] - lower[1])
    expected = STIFFNESS * weights[1] * (zone - inside) ** 2 / (2 * zone)
    np.testing.assert_allclose(pushes, expected, rtol=1e-6)
    np.testing.assert_allclose(guard.zones, share * (upper - lower))


def test_limit_guard_pushes_back_from_each_limit_with_its_documented_curvature():
    """Inside a zone the gradient points away from the limit; at the limit the guard's own
    curvature is STIFFNESS times the joint's weight (finite differences of the gradient)."""
    guard = LimitGuard(
        RestPosture([0.0, 0.0], [2.0, 0.5]), [-1.0, -1.0], [1.0, 1.0], [0.0, 0.0], 0.2
    )
    np.testing.assert_allclose(guard.zones, 0.4)
    base = guard.base
    for joint, weight in ((0, 2.0), (1, 0.5)):
        for limit, inward in ((1.0, -1.0), (-1.0, 1.0)):
            q = np.zeros(2)
            q[joint] = limit + inward * 1e-4  # just inside the limit
            push = guard.gradient(q)[joint] - base.gradient(q)[joint]
            assert push * inward < 0  # descending Ω moves the joint inward
            curvature = _central(guard.gradient, q, step=1e-6)[joint, joint] - weight
            assert curvature == pytest.approx(STIFFNESS * weight * (1 - 1e-4 / 0.4), rel=1e-6)
            q[joint] = limit + inward * 0.45  # 0.05 short of the zone: no push
            assert guard.gradient(q)[joint] == base.gradient(q)[joint]


def test_limit_guard_leaves_unbounded_joints_unguarded_and_pushes_a_start_at_a_limit_inward():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no "invalid value" from -inf + inf on the way
        guard = LimitGuard(RestPosture([0.0, 1.0, 0.0]), [-np.inf, -1.0, -1.0], [np.inf, 1.0, 1.0],
                           [0.0, 1.0, 0.0], 0.2)  # fmt: skip
    np.testing.assert_array_equal(guard.active, [False, True, True])
    q = np.array([1e6, 0.0, 0.0])
    assert guard.value(q) == guard.base.value(q)
    push = guard.gradient(np.array([0.0, 1.0, 0.0]))  # at the start, on joint 2's upper limit
    np.testing.assert_allclose(push, [0.0, STIFFNESS * 0.4 / 2, 0.0])  # κ w a / 2, toward +


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        ((np.zeros(2), np.ones(2), [0.5, 0.5], 0.0), r"LimitGuard.share: must be in \(0, 0.5\]"),
        ((np.zeros(2), np.ones(2), [0.5, 0.5], 0.6), r"LimitGuard.share: must be in \(0, 0.5\]"),
        ((np.zeros(2), np.ones(2), [0.5, 1.5], 0.1), r"LimitGuard.start: is outside the limits"),
        ((np.zeros(2), np.ones(3), [0.5, 0.5], 0.1), r"LimitGuard: limits \(2,\), \(3,\)"),
    ],
)
def test_bad_limit_guard_parameters(arguments, message):
    with pytest.raises(ConfigurationError, match=message):
        LimitGuard(JointDisplacement(), *arguments)
    with pytest.raises(ConfigurationError, match=r"LimitGuard.weights: must be 2 numbers > 0"):
        LimitGuard(JointDisplacement(), np.zeros(2), np.ones(2), [0.5, 0.5], 0.1, [1.0, -1.0])


def test_limit_guard_refuses_a_posture_of_another_size():
    guard = LimitGuard(JointDisplacement(), np.zeros(2), np.ones(2), [0.5, 0.5], 0.1)
    for method in (guard.value, guard.gradient, guard.hessian):  # never read past the limits
        with pytest.raises(
            ConfigurationError, match=r"defined for 2 joints, got q of shape \(3,\)"
        ):
            method(np.full(3, 0.5))
