"""The strategy-2 criterion a scenario's ``[strategy]`` table asks for, built for one arm."""

from __future__ import annotations

import numpy as np

from nnac.exceptions import ConfigurationError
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


def criterion_for(strategy: dict, auto_gains: bool, robot, q0: np.ndarray) -> RedundancyCriterion:
    """Ω for ``robot`` from a ``[strategy]`` table (the paper's ½qᵀq by default), with a
    :class:`~nnac.tasks.criteria.LimitGuard` where ``limit_guard`` asks for one.

    Args:
        strategy: The table: ``criterion``, ``rest`` and ``weights`` (rest_posture), ``limit_guard``.
        auto_gains: Whether the scenario derives its gains; then ``weights`` and ``limit_guard``
            default to ``"auto"`` (√(M_jj/max M_kk) at q0, and a zone of
            :data:`nnac.setup.tuning.LIMIT_GUARD_SHARE`), else to 1 and no guard.
        q0: The start posture [rad], (n,): the rest posture's default and the guard's start.

    Raises:
        ConfigurationError: an unknown criterion, or a ``limit_guard`` that is not a share in
            [0, 0.5] or ``"auto"``.
    """
    base = _base(strategy, auto_gains, robot, q0)
    share = _guard_share(strategy, auto_gains)
    if share == 0.0:
        return base
    return LimitGuard(base, robot.lower_limits, robot.upper_limits, q0, share)


def _base(strategy: dict, auto_gains: bool, robot, q0: np.ndarray) -> RedundancyCriterion:
    kind = strategy.get("criterion", "joint_displacement")
    if kind == "joint_displacement":
        return JointDisplacement()
    if kind == "rest_posture":
        rest = strategy.get("rest")
        rest = q0 if rest is None else rest
        weights = strategy.get("weights", AUTO if auto_gains else 1.0)
        if isinstance(weights, str) and weights == AUTO:
            weights = inertia_weights(robot, q0)
        return RestPosture(rest, weights)
    if kind == "joint_limits":
        return JointLimits.from_robot(robot)
    raise ConfigurationError(
        "strategy.criterion", f"unknown {kind!r}; valid: {', '.join(CRITERIA)}"
    )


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
