"""The built-in criteria a scenario names, each with the parameters its table takes and how it is
built for one arm (:data:`BUILT_INS`).

A builder gets the :class:`CriterionContext` (the arm, its start posture, whether the gains are
derived, the ``[strategy]`` table and the scenario's obstacles) and the parameters of the
criterion's own table; it returns the criterion, unguarded (the limit guard is added on top).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from nnac.checks import shown
from nnac.exceptions import ConfigurationError
from nnac.setup.criterion_loading import WHERE
from nnac.setup.tuning import inertia_weights
from nnac.tasks.criteria import (
    Clearance,
    JointDisplacement,
    JointLimits,
    Manipulability,
    RedundancyCriterion,
    RestPosture,
    SelfCollision,
    WeightedSum,
)
from nnac.tasks.criteria.distance_barrier import INNER, SAFETY

AUTO = "auto"
#: The rest posture's weight beside −log w in the ``manipulability`` built-in
#: (:func:`_manipulability`): the rest posture as the default criterion has it, the lightest of
#: 0.25, 0.5 and 1 with which no torque saturated on any arm measured (docs/strategies.md).
POSTURE_WEIGHT = 1.0


@dataclass(frozen=True)
class CriterionContext:
    """What a built-in criterion may be built from.

    Attributes:
        robot: The arm (:class:`~nnac.model.robot.Robot`).
        q0: The start posture [rad], (n,).
        auto_gains: Whether the scenario derives its gains (``weights = "auto"`` by default then).
        strategy: The ``[strategy]`` table (its ``rest`` and ``weights`` are the rest posture's
            defaults, as before criteria had tables of their own).
        obstacles: The scenario's :class:`~nnac.model.obstacles.Obstacle` list.
    """

    robot: object
    q0: np.ndarray
    auto_gains: bool
    strategy: dict
    obstacles: tuple = ()


@dataclass(frozen=True)
class BuiltIn:
    """A built-in criterion: the parameters its table takes and its builder."""

    parameters: tuple[str, ...]
    build: Callable[[CriterionContext, dict], RedundancyCriterion]


def _joint_displacement(context: CriterionContext, parameters: dict) -> RedundancyCriterion:
    return JointDisplacement()


def _rest_posture(context: CriterionContext, parameters: dict) -> RedundancyCriterion:
    options = {**context.strategy, **parameters}
    rest = options.get("rest")
    rest = context.q0 if rest is None else rest
    weights = options.get("weights", AUTO if context.auto_gains else 1.0)
    if isinstance(weights, str) and weights == AUTO:
        weights = inertia_weights(context.robot, context.q0)
    return RestPosture(rest, weights)


def _joint_limits(context: CriterionContext, parameters: dict) -> RedundancyCriterion:
    return JointLimits.from_robot(context.robot)


def _manipulability(context: CriterionContext, parameters: dict) -> RedundancyCriterion:
    """−log w (:class:`~nnac.tasks.criteria.Manipulability`) plus ``posture_weight`` (default
    :data:`POSTURE_WEIGHT`; 0: −log w alone) times the ``rest_posture`` built-in (its ``rest`` and
    ``weights``). w alone holds no self-motion that only turns the tool about its own point (the
    wrist's last joint, on most arms: J_e is singular there, which the augmented task refuses),
    and its curvature along an elbow's swivel is weak and changes sign, so that the arm chases
    its optimum with more torque than it has (docs/strategies.md has the measurements)."""
    criterion = Manipulability(context.robot.task_kinematics)
    weight = parameters.get("posture_weight", POSTURE_WEIGHT)
    number = isinstance(weight, (int, float)) and not isinstance(weight, bool)
    if not number or not (np.isfinite(weight) and weight >= 0):
        raise ConfigurationError(
            WHERE, f"manipulability: posture_weight must be a number ≥ 0, got {shown(weight)}"
        )
    if weight == 0:
        return criterion
    posture = _rest_posture(context, {k: v for k, v in parameters.items() if k != "posture_weight"})
    return WeightedSum([criterion, posture], [1.0, float(weight)])


def _clearance(context: CriterionContext, parameters: dict) -> RedundancyCriterion:
    """Refuses a start inside an obstacle here, before the run."""
    safety = parameters.get("safety", SAFETY)
    return Clearance(context.robot, context.obstacles, safety, start=context.q0,
                     hessian=parameters.get("hessian", "plane"),
                     inner=parameters.get("inner", INNER))  # fmt: skip


def _self_collision(context: CriterionContext, parameters: dict) -> RedundancyCriterion:
    return SelfCollision(context.robot, parameters.get("safety", SAFETY), start=context.q0,
                         hessian=parameters.get("hessian", "plane"),
                         inner=parameters.get("inner", INNER))  # fmt: skip


#: Every built-in criterion by the name a scenario gives it.
BUILT_INS: dict[str, BuiltIn] = {
    "joint_displacement": BuiltIn((), _joint_displacement),
    "rest_posture": BuiltIn(("rest", "weights"), _rest_posture),
    "joint_limits": BuiltIn((), _joint_limits),
    "manipulability": BuiltIn(("posture_weight", "rest", "weights"), _manipulability),
    "clearance": BuiltIn(("safety", "hessian", "inner"), _clearance),
    "self_collision": BuiltIn(("safety", "hessian", "inner"), _self_collision),
}
