"""Every task class against finite differences: J, J̇ and every ∂J/∂q_k, on three arms.

One check for every task nnac has, as mink has one for each of its tasks: the Cartesian task as a
position, a pose and an approach-axis task, and the augmented task of strategy 2 with each shipped
criterion, on the planar 3R arm, the Panda and a random 7-joint arm of the collection, at random
postures.

* J: central differences of the task's error chart, the coordinates the controller compares,
  d(q) = x − x_d from :meth:`~nnac.tasks.cartesian.Task.relative` with x_d = X(q₀): position rows
  x(q) − x(q₀), a pose task's orientation rows log₃(R(q) R(q₀)ᵀ), the axis task's chart rows, the
  h rows h(q) − h(q₀) with the basis aligned to q₀'s (:meth:`~nnac.tasks.cartesian.Task.peek`).
  d is X's chart centred on q₀, so ∂d/∂q at q₀ is what J must be, whatever the rows.
* J̇(q, q̇) against (J(q + εq̇) − J(q − εq̇)) / 2ε, and ∂J/∂q_k (the (n, m, n) layout of
  :mod:`nnac.model.jacobian_derivatives`, entry k) against (J(q + εe_k) − J(q − εe_k)) / 2ε,
  J taken from the task itself. nnac computes J̇ and ∂J/∂q for the tool's rows (the robot's
  :meth:`~nnac.model.task_kinematics.TaskKinematics.jacobian_time_derivative` and
  ``jacobian_derivatives``), which are all of a Cartesian task's rows and the first m of an
  augmented task's; nothing in nnac asks for the h rows' J̇ (no controller or diagnostic uses it).

Tolerance. A central difference with step ε is off by ε²/6·|f‴| (truncation) plus about
2⁻⁵²·|f|/ε (rounding, larger where f is computed with digits lost: a pose task's x holds the rotation
vector log₃(R), whose rounding grows as R's angle nears π, as the Panda's tool pointing down does).
At ε = 1e-5 rad the largest disagreement over all cases here is 2e-8 relative (the Panda's pose
rows; it grows as 1/ε, 2e-7 at ε = 1e-6); at ε = 1e-4 it is 2e-7 (truncation in the h rows of
the random arm's pose task, where J⁺ is large; it grows as ε²). Asserted at ε = 1e-5:
‖exact − difference‖ ≤ 1e-6 · max(‖difference‖, 1), fifty times above the worst seen and far
below any sign or term gone wrong (an error of order 1).
"""

from __future__ import annotations

import functools
import inspect

import numpy as np
import pinocchio as pin
import pytest
from conftest import joint_origin, load_robot, random_arm

from nnac import Robot
from nnac.model.collision import clearances
from nnac.model.obstacles import Obstacle
from nnac.tasks.augmented import AugmentedTask, NullSpace
from nnac.tasks.cartesian import CartesianTask, Task
from nnac.tasks.criteria import (
    ArmCriterion,
    Clearance,
    JointDisplacement,
    JointLimits,
    LimitGuard,
    Manipulability,
    RedundancyCriterion,
    RestPosture,
    SelfCollision,
    WeightedSum,
)
from nnac.trajectories import ConstantOrientation, MinimumJerkLine, PoseTrajectory

#: The finite-difference step [rad] (see the module docstring for the error it makes).
STEP = 1e-5
#: ‖exact − difference‖ allowed, relative to max(‖difference‖, 1).
TOLERANCE = 1e-6
#: Postures per case.
POSTURES = 3

ARMS = ("planar3r", "panda", "random")
VARIANTS = {"position": "none", "pose": "full", "axis": "axis"}


@functools.cache
def arm(name: str, variant: str) -> Robot:
    """The arm with the task rows of ``variant`` (position, pose or axis)."""
    orientation = VARIANTS[variant]
    if name == "random":
        return random_arm(1, 7, orientation)
    if orientation == "none":
        return load_robot(name)
    return Robot.load(name, orientation=orientation)


class GradientOnly(RedundancyCriterion):
    """Ω = Σ (q_k − r_k)⁴/4 + (q₁ − r₁)(q₂ − r₂): no Hessian of its own, coupled joints (the
    augmented task differentiates its gradient along the null space)."""

    def __init__(self, n: int):
        self.rest = np.linspace(0.3, -0.2, n)

    def value(self, q):
        d = np.asarray(q) - self.rest
        return float(np.sum(d**4) / 4 + d[0] * d[1])

    def gradient(self, q):
        d = np.asarray(q) - self.rest
        gradient = d**3
        gradient[0] += d[1]
        gradient[1] += d[0]
        return gradient


class ElbowHeight(ArmCriterion):
    """Ω = ½ (z of the middle joint's origin − 0.3)²: reads the arm (a point's placement and its
    Jacobian from the pass's data), no Hessian of its own (differenced through passes)."""

    def __init__(self, robot: Robot):
        super().__init__(robot.task_kinematics)
        self.joint = 1 + robot.n // 2

    def value_at(self, arm):
        return 0.5 * (arm.data.oMi[self.joint].translation[2] - 0.3) ** 2

    def gradient_at(self, arm):
        point = arm.data.oMi[self.joint].translation
        return (point[2] - 0.3) * arm.point_jacobian(self.joint, point)[2]


@functools.cache
def ball_beside(robot: Robot) -> Obstacle:
    """A sphere a few centimetres from the arm's middle link at its start, so that a clearance of
    0.3 m acts at the postures tested (the first placement that is clear of the arm)."""
    middle = joint_origin(robot, 1 + robot.n // 2, robot.start_posture)
    for offset in (0.12, 0.16, 0.2, 0.25):
        for axis in (np.array(v, dtype=float) for v in np.eye(3).tolist() + (-np.eye(3)).tolist()):
            ball = Obstacle("sphere", tuple(middle + offset * axis), radius=0.04)
            if clearances(robot, (ball,), robot.start_posture[None])[0] > 0.02:
                return ball
    raise AssertionError(f"no clear place for a ball beside {robot.name}")


def criteria(robot: Robot) -> dict[str, RedundancyCriterion]:
    """Every shipped criterion, sized for ``robot`` (the guard with wide zones, so that some
    postures are inside one), and one without a Hessian, alone and guarded. Manipulability with a
    rest posture, as the built-in has it: alone, w does not see the Panda's flange roll (J_e is
    singular, and ``reset`` refuses it)."""
    n, lower, upper = robot.n, robot.lower_limits, robot.upper_limits
    rest = RestPosture(np.linspace(-0.4, 0.6, n), np.linspace(1.0, 2.0, n))
    return {
        "joint_displacement": JointDisplacement(),
        "rest_posture": rest,
        "joint_limits": JointLimits(lower, upper),
        "limit_guard": LimitGuard(rest, lower, upper, robot.start_posture, 0.3),
        "gradient_only": GradientOnly(n),
        "guarded_gradient_only": LimitGuard(
            GradientOnly(n), lower, upper, robot.start_posture, 0.3
        ),
        "weighted_sum": WeightedSum([rest, GradientOnly(n)], [1.0, 0.5]),
        "manipulability": WeightedSum([Manipulability(robot.task_kinematics), rest], [1.0, 1.0]),
        "clearance": LimitGuard(
            WeightedSum([rest, Clearance(robot, (ball_beside(robot),), safety=0.3)], [1.0, 2.0]),
            lower,
            upper,
            robot.start_posture,
            0.3,
        ),
        # two safety distances: a pair of some arm acts at the postures tested under either
        # with a rest posture, which holds the self-motions no pair acts on (alone J_e is singular)
        "self_collision": WeightedSum(
            [rest, SelfCollision(robot, 0.15), SelfCollision(robot, 0.4)], [1.0, 1.0, 1.0]
        ),
        "arm_gradient_only": LimitGuard(
            WeightedSum([rest, ElbowHeight(robot)], [1.0, 2.0]),
            lower,
            upper,
            robot.start_posture,
            0.3,
        ),
    }


def holding(robot: Robot):
    """A trajectory of the task's kind that holds the start (the derivatives do not use it)."""
    q0 = robot.start_posture
    if robot.orientation == "none":
        start = robot.position(q0)
        return MinimumJerkLine(start, start, 1.0)
    start = robot.tool_position(q0)
    return PoseTrajectory(
        MinimumJerkLine(start, start, 1.0), ConstantOrientation(pin.log3(robot.tool_rotation(q0)))
    )


def build(name: str, variant: str, criterion: str | None) -> Task:
    robot = arm(name, variant)
    cartesian = CartesianTask(robot, holding(robot))
    if criterion is None:
        return cartesian
    return AugmentedTask(cartesian, criteria(robot)[criterion])


CASES = [(name, variant, None) for name in ARMS for variant in VARIANTS if name != "planar3r"
         or variant == "position"]  # fmt: skip
CASES += [
    (name, "position", criterion) for name in ARMS for criterion in criteria(load_robot("planar3r"))
]
CASES += [
    (name, variant, "rest_posture") for name in ("panda", "random") for variant in ("pose", "axis")
]
CASES += [("panda", "axis", "limit_guard"), ("panda", "pose", "gradient_only")]


def _id(case) -> str:
    name, variant, criterion = case
    return f"{name}-{variant}" + ("" if criterion is None else f"-augmented-{criterion}")


def postures(robot: Robot, rng: np.random.Generator):
    """Postures near the start (the axis task's chart holds 60° about it), 15 % of each range away
    from the limits, with the tool rows' J well conditioned (σ_min ≥ 0.01)."""
    margin = 0.15 * np.where(np.isfinite(robot.upper_limits - robot.lower_limits),
                             robot.upper_limits - robot.lower_limits, 0.0)  # fmt: skip
    low, high = robot.lower_limits + margin, robot.upper_limits - margin
    found = 0
    while found < POSTURES:
        q = np.clip(robot.start_posture + 0.3 * rng.normal(size=robot.n), low, high)
        if np.linalg.svd(robot.jacobian(q), compute_uv=False)[-1] >= 1e-2:
            found += 1
            yield q


def _close(exact: np.ndarray, difference: np.ndarray, what: str) -> None:
    error = np.linalg.norm(exact - difference)
    bound = TOLERANCE * max(np.linalg.norm(difference), 1.0)
    assert error <= bound, f"{what}: ‖exact − difference‖ = {error:.3g} > {bound:.3g}"


def _unit(n: int, k: int) -> np.ndarray:
    unit = np.zeros(n)
    unit[k] = STEP
    return unit


def plane_correction(task: Task, q: np.ndarray) -> np.ndarray:
    """J_e less the exact ∂X/∂q at q, (n, n): c·Nᵀ(H − ∇²Ω) on the h rows, H the Hessian the
    criterion gives J_h (``terms_at``: a distance barrier's witness plane, ∇²Ω for every other
    criterion) and N the first step's basis at q; zero for a Cartesian task."""
    n = task.robot.n
    correction = np.zeros((task.dimension, n))
    if not isinstance(task, AugmentedTask) or not task.criterion.reads_arm:
        return correction
    kinematics = task.robot  # the task's TaskKinematics
    state = kinematics.arm_state(q, kinematics.model.createData())
    given, exact = task.criterion.terms_at(state)[2], task.criterion.hessian_at(state)
    tool = task.tool_dimension
    basis = NullSpace(task.peek(q)[1][:tool]).basis
    correction[tool:] = task.scale * basis.T @ (given - exact)
    return correction


@pytest.mark.parametrize("case", CASES, ids=_id)
def test_j_j_dot_and_dj_dq_match_central_differences(case, rng):
    """J_e against differences of X, less :func:`plane_correction` (nonzero for the distance
    criteria at some posture tested, so their witness-plane J_h is checked to be exactly that)."""
    task = build(*case)
    robot = arm(case[0], case[1])  # the task keeps its kinematics only; the postures need the start
    n, tool = robot.n, task.tool_dimension
    corrected = 0.0
    for q in postures(robot, rng):
        task.reset(q)
        x0, measured = task.measure(q)  # the first step's J (strategy 2: the numpy path)
        correction = plane_correction(task, q)
        corrected = max(corrected, float(np.linalg.norm(correction)))
        measured = measured - correction

        def chart(q_at, x0=x0):
            x, xd = task.relative(task.peek(q_at)[0], x0)  # aligned to q's basis
            return x - xd

        peeked = task.peek(q)[1] - correction  # a later step's (strategy 2: the compiled path)
        difference = np.column_stack(
            [(chart(q + _unit(n, k)) - chart(q - _unit(n, k))) / (2 * STEP) for k in range(n)]
        )
        assert measured.shape == (task.dimension, n)
        _close(measured, difference, "J of the first step")
        _close(peeked, difference, "J of a later step")

        def jacobian(q_at):
            return task.peek(q_at)[1][:tool]

        qd = rng.normal(size=n)
        j_dot = (jacobian(q + STEP * qd) - jacobian(q - STEP * qd)) / (2 * STEP)
        _close(robot.jacobian_time_derivative(q, qd), j_dot, "J̇")
        derivatives = robot.jacobian_derivatives(q)
        assert derivatives.shape == (n, tool, n)
        for k in range(n):
            partial = (jacobian(q + _unit(n, k)) - jacobian(q - _unit(n, k))) / (2 * STEP)
            _close(derivatives[k], partial, f"∂J/∂q_{k}")
    # the planar arm's three capsules have one self pair, out of reach at these postures
    if case[2] == "clearance" or (case[2] == "self_collision" and case[0] != "planar3r"):
        assert corrected > 1e-3, "no posture tested had a pair whose witness plane differs"


def _subclasses(cls) -> set:
    found = set()
    for sub in cls.__subclasses__():
        found |= {sub} | _subclasses(sub)
    return found


def test_every_task_class_and_criterion_nnac_ships_has_a_case():
    """A new Task subclass or criterion in nnac fails here until the check above covers it."""
    shipped = {c for c in _subclasses(Task) if c.__module__.startswith("nnac.")}
    assert shipped == {CartesianTask, AugmentedTask}, shipped
    variants = {robot_variant for _, robot_variant, criterion in CASES if criterion is None}
    assert variants == set(VARIANTS)
    criterion_classes = {
        c
        for c in _subclasses(RedundancyCriterion)
        if c.__module__.startswith("nnac.") and not inspect.isabstract(c)
    }
    covered = set()
    for _, _, name in CASES:
        if name is not None:
            covered |= _classes_in(criteria(load_robot("planar3r"))[name])
    assert covered - {GradientOnly, ElbowHeight} == criterion_classes, criterion_classes - covered


def _classes_in(criterion) -> set[type]:
    """The criterion's class and those of the criteria it is made of (a guard's base, a sum's
    terms)."""
    inner = [getattr(criterion, "base", None), *getattr(criterion, "terms", ())]
    found = {type(criterion)}
    for part in inner:
        if part is not None:
            found |= _classes_in(part)
    return found
