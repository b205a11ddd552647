"""The strategy-2 criterion a scenario's ``[strategy]`` table asks for, built for one arm.

``criterion`` is a built-in name (:data:`CRITERIA`, :mod:`nnac.setup.built_in_criteria`), a user's
class (``"module:Class"``, ``"file.py:Class"``, :mod:`nnac.setup.criterion_loading`), either as a
table with parameters (``{name = "rest_posture"}``, ``{name = "file.py:ElbowAt", target = 1.2}``),
a weighted sum of such terms (``"rest_posture+clearance"``, or a list
``["rest_posture", {name = "clearance", weight = 2.0}]``, each table's ``weight`` 1 by default),
or, from Python, a :class:`~nnac.tasks.criteria.RedundancyCriterion` instance. A user's criterion is
checked at the start (:mod:`nnac.setup.criterion_check`) and gets the same limit guard and derived
gains as a built-in one.
"""

from __future__ import annotations

import numpy as np

from nnac.checks import label, shown
from nnac.exceptions import ConfigurationError
from nnac.setup.built_in_criteria import AUTO, BUILT_INS, CriterionContext
from nnac.setup.criterion_check import check_criterion
from nnac.setup.criterion_loading import (
    WHERE,
    build,
    check_parameters,
    is_user_name,
    split_spec,
)
from nnac.setup.tuning import LIMIT_GUARD_SHARE
from nnac.tasks.criteria import LimitGuard, RedundancyCriterion, WeightedSum

#: The criteria a scenario names.
CRITERIA = tuple(BUILT_INS)
#: The key of a term's table that weighs it in a sum.
WEIGHT = "weight"
_VALID = f'valid: {", ".join(CRITERIA)}, or your own class as "module:Class" or "file.py:Class"'


def terms_of(spec) -> list:
    """The terms of a criterion entry: a list's items, a ``"a+b"`` string's parts, else the entry
    itself as the one term.

    Raises:
        ConfigurationError: an empty list or an empty part.
    """
    if isinstance(spec, (list, tuple)):
        if not spec:
            raise ConfigurationError(WHERE, "an empty list names no criterion")
        return list(spec)
    if isinstance(spec, str) and "+" in spec:
        parts = spec.split("+")
        if all(part in CRITERIA or is_user_name(part) for part in parts):
            return parts
        if any(not part for part in parts):
            raise ConfigurationError(WHERE, f"{shown(spec)} has an empty term")
    return [spec]


def _term(spec) -> tuple[str, dict, float]:
    """A term's name, its parameters without ``weight``, and its weight."""
    name, parameters = split_spec(spec)
    weight = parameters.pop(WEIGHT, 1.0)
    number = isinstance(weight, (int, float)) and not isinstance(weight, bool)
    if not number or not (np.isfinite(weight) and weight > 0):
        raise ConfigurationError(
            WHERE, f"{label(name)}: weight must be a number > 0, got {shown(weight)}"
        )
    return name, parameters, float(weight)


def check_spec(spec) -> None:
    """Refuse a ``criterion`` entry before any arm is loaded: its form, an unknown name, a user's
    class that cannot be loaded or does not take the parameters given (its figures are checked
    when it is built for the arm, :func:`criterion_for`).

    Raises:
        ConfigurationError: one line saying which.
    """
    for term in terms_of(spec):
        if isinstance(term, RedundancyCriterion):
            continue
        name, parameters, _ = _term(term)
        if name in CRITERIA:
            _built_in_parameters(name, parameters)
        elif is_user_name(name):
            check_parameters(name, parameters)
        else:
            raise ConfigurationError(WHERE, f"unknown {shown(name)}; {_VALID}")


def _built_in_parameters(name: str, parameters: dict) -> None:
    takes = BUILT_INS[name].parameters
    unknown = sorted(set(parameters) - set(takes))
    if unknown:
        listed = ", ".join((*takes, WEIGHT))
        raise ConfigurationError(
            WHERE,
            f"{label(name)} takes no parameter {shown(unknown[0])} (its parameters: {listed})",
        )


def described(strategy: dict) -> dict:
    """A ``[strategy]`` table that JSON takes: a criterion instance as its ``to_dict()``."""
    criterion = strategy.get("criterion")
    if isinstance(criterion, RedundancyCriterion):
        return {**strategy, "criterion": criterion.to_dict()}
    if isinstance(criterion, (list, tuple)):
        terms = [t.to_dict() if isinstance(t, RedundancyCriterion) else t for t in criterion]
        return {**strategy, "criterion": terms}
    return strategy


def criterion_for(
    strategy: dict, auto_gains: bool, robot, q0: np.ndarray, obstacles: tuple = ()
) -> RedundancyCriterion:
    """Ω for ``robot`` from a ``[strategy]`` table (the paper's ½qᵀq by default), with a
    :class:`~nnac.tasks.criteria.LimitGuard` where ``limit_guard`` asks for one.

    Args:
        strategy: The table: ``criterion`` (see the module docstring), ``rest`` and ``weights``
            (rest_posture; its table's own win), ``limit_guard``.
        auto_gains: Whether the scenario derives its gains; then ``weights`` and ``limit_guard``
            default to ``"auto"`` (√(M_jj/max M_kk) at q0, and a zone of
            :data:`nnac.setup.tuning.LIMIT_GUARD_SHARE`), else to 1 and no guard.
        q0: The start posture [rad], (n,): the rest posture's default and the guard's start.
        obstacles: The scenario's obstacles (:class:`~nnac.model.obstacles.Obstacle`), for the
            criteria that keep clear of them.

    Raises:
        ConfigurationError: an unknown criterion, a user's criterion that cannot be loaded or
            built or fails its check at q0 (:func:`nnac.setup.criterion_check.check_criterion`),
            or a ``limit_guard`` that is not a share in [0, 0.5] or ``"auto"``.
    """
    context = CriterionContext(robot, q0, auto_gains, strategy, tuple(obstacles))
    terms = terms_of(strategy.get("criterion", "joint_displacement"))
    built = [_built_term(term, context) for term in terms]
    if len(built) == 1 and built[0][1] == 1.0:
        base = built[0][0]
    else:
        base = WeightedSum([criterion for criterion, _ in built], [w for _, w in built])
    share = _guard_share(strategy, auto_gains)
    if share == 0.0:
        return base
    return LimitGuard(base, robot.lower_limits, robot.upper_limits, q0, share)


def _built_term(spec, context: CriterionContext) -> tuple[RedundancyCriterion, float]:
    robot, q0 = context.robot, context.q0
    if isinstance(spec, RedundancyCriterion):
        check_criterion(spec, q0, robot.joint_names)
        return spec, 1.0
    name, parameters, weight = _term(spec)
    if is_user_name(name):
        criterion = build(name, parameters, robot, q0)
        check_criterion(criterion, q0, robot.joint_names, name)
        return criterion, weight
    if name not in CRITERIA:
        raise ConfigurationError(WHERE, f"unknown {shown(name)}; {_VALID}")
    _built_in_parameters(name, parameters)
    return BUILT_INS[name].build(context, parameters), weight


def criterion_notes(criterion: RedundancyCriterion) -> list[str]:
    """The one-line notes of a criterion and of the criteria it is made of (a guard's base, a sum's
    terms): an arm whose collision geometry is approximated, pairs of links left out."""
    found = list(getattr(criterion, "notes", ()))
    for part in (getattr(criterion, "base", None), *getattr(criterion, "terms", ())):
        if part is not None:
            found += criterion_notes(part)
    return found


def _guard_share(strategy: dict, auto_gains: bool) -> float:
    """The guard's zone as a share of each joint's range; 0 for no guard."""
    share = strategy.get("limit_guard", AUTO if auto_gains else 0.0)
    if isinstance(share, str) and share == AUTO:
        return LIMIT_GUARD_SHARE
    number = isinstance(share, (int, float)) and not isinstance(share, bool)
    if not number or not 0.0 <= share <= 0.5:
        raise ConfigurationError(
            "strategy.limit_guard",
            f"must be a share of each joint's range in [0, 0.5] (0: none) or 'auto', got {shown(share)}",
        )
    return float(share)
