"""The strategy-2 criterion a scenario's ``[strategy]`` table asks for, built for one arm.

``criterion`` is a built-in name (:data:`CRITERIA`), a user's class (``"module:Class"``,
``"file.py:Class"``, :mod:`nnac.setup.criterion_loading`), either as a table with parameters
(``{name = "rest_posture"}``, ``{name = "file.py:ElbowAt", target = 1.2}``), or, from Python, a
:class:`~nnac.tasks.criteria.RedundancyCriterion` instance. A user's criterion is checked at the
start (:mod:`nnac.setup.criterion_check`) and gets the same limit guard and derived gains as a
built-in one.
"""

from __future__ import annotations

import numpy as np

from nnac.exceptions import ConfigurationError
from nnac.setup.criterion_check import check_criterion
from nnac.setup.criterion_loading import WHERE, build, check_parameters, is_user_name, split_spec
from nnac.setup.tuning import LIMIT_GUARD_SHARE, inertia_weights
from nnac.tasks.criteria import (
    JointDisplacement,
    JointLimits,
    LimitGuard,
    RedundancyCriterion,
    RestPosture,
)

#: The criteria a scenario names, and the value that lets nnac choose (for any scenario key).
CRITERIA = ("joint_displacement", "rest_posture", "joint_limits")
AUTO = "auto"
#: The parameters a built-in criterion's table takes (besides ``name``).
BUILT_IN_PARAMETERS = {"joint_displacement": (), "rest_posture": ("rest", "weights"),
                       "joint_limits": ()}  # fmt: skip
_VALID = f'valid: {", ".join(CRITERIA)}, or your own class as "module:Class" or "file.py:Class"'


def check_spec(spec) -> None:
    """Refuse a ``criterion`` entry before any arm is loaded: its form, an unknown name, a user's
    class that cannot be loaded or does not take the parameters given (its figures are checked
    when it is built for the arm, :func:`criterion_for`).

    Raises:
        ConfigurationError: one line saying which.
    """
    if isinstance(spec, RedundancyCriterion):
        return
    name, parameters = split_spec(spec)
    if name in CRITERIA:
        _built_in_parameters(name, parameters)
    elif is_user_name(name):
        check_parameters(name, parameters)
    else:
        raise ConfigurationError(WHERE, f"unknown {name!r}; {_VALID}")


def _built_in_parameters(name: str, parameters: dict) -> None:
    unknown = sorted(set(parameters) - set(BUILT_IN_PARAMETERS[name]))
    if unknown:
        takes = ", ".join(BUILT_IN_PARAMETERS[name]) or "none"
        raise ConfigurationError(
            WHERE, f"{name} takes no parameter {unknown[0]!r} (its parameters: {takes})"
        )


def described(strategy: dict) -> dict:
    """A ``[strategy]`` table that JSON takes: a criterion instance as its ``to_dict()``."""
    criterion = strategy.get("criterion")
    if not isinstance(criterion, RedundancyCriterion):
        return strategy
    return {**strategy, "criterion": criterion.to_dict()}


def criterion_for(strategy: dict, auto_gains: bool, robot, q0: np.ndarray) -> RedundancyCriterion:
    """Ω for ``robot`` from a ``[strategy]`` table (the paper's ½qᵀq by default), with a
    :class:`~nnac.tasks.criteria.LimitGuard` where ``limit_guard`` asks for one.

    Args:
        strategy: The table: ``criterion`` (see the module docstring), ``rest`` and ``weights``
            (rest_posture; its table's own win), ``limit_guard``.
        auto_gains: Whether the scenario derives its gains; then ``weights`` and ``limit_guard``
            default to ``"auto"`` (√(M_jj/max M_kk) at q0, and a zone of
            :data:`nnac.setup.tuning.LIMIT_GUARD_SHARE`), else to 1 and no guard.
        q0: The start posture [rad], (n,): the rest posture's default and the guard's start.

    Raises:
        ConfigurationError: an unknown criterion, a user's criterion that cannot be loaded or
            built or fails its check at q0 (:func:`nnac.setup.criterion_check.check_criterion`),
            or a ``limit_guard`` that is not a share in [0, 0.5] or ``"auto"``.
    """
    base = _base(strategy, auto_gains, robot, q0)
    share = _guard_share(strategy, auto_gains)
    if share == 0.0:
        return base
    return LimitGuard(base, robot.lower_limits, robot.upper_limits, q0, share)


def _base(strategy: dict, auto_gains: bool, robot, q0: np.ndarray) -> RedundancyCriterion:
    spec = strategy.get("criterion", "joint_displacement")
    if isinstance(spec, RedundancyCriterion):
        check_criterion(spec, q0, robot.joint_names)
        return spec
    name, parameters = split_spec(spec)
    if is_user_name(name):
        criterion = build(name, parameters, robot, q0)
        check_criterion(criterion, q0, robot.joint_names, name)
        return criterion
    check_spec(spec)
    if name == "joint_displacement":
        return JointDisplacement()
    if name == "rest_posture":
        options = {**strategy, **parameters}
        rest = options.get("rest")
        rest = q0 if rest is None else rest
        weights = options.get("weights", AUTO if auto_gains else 1.0)
        if isinstance(weights, str) and weights == AUTO:
            weights = inertia_weights(robot, q0)
        return RestPosture(rest, weights)
    return JointLimits.from_robot(robot)


def _guard_share(strategy: dict, auto_gains: bool) -> float:
    """The guard's zone as a share of each joint's range; 0 for no guard."""
    share = strategy.get("limit_guard", AUTO if auto_gains else 0.0)
    if isinstance(share, str) and share == AUTO:
        return LIMIT_GUARD_SHARE
    number = isinstance(share, (int, float)) and not isinstance(share, bool)
    if not number or not 0.0 <= share <= 0.5:
        raise ConfigurationError(
            "strategy.limit_guard",
            f"must be a share of each joint's range in [0, 0.5] (0: none) or 'auto', got {share!r}",
        )
    return float(share)
