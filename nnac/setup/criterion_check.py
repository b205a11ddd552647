"""A user's criterion checked at the start posture, before any run: its figures, not its code.

Strategy 2 differentiates Ω twice every step (h = Nᵀ∇Ω and its Jacobian need ∇²Ω), so a gradient
that is not Ω's own drives the redundant joints somewhere Ω does not say, without any error. Here
each figure is compared with central differences at q0 [rad], (n,):

* the step for joint k is h_k = :data:`STEP` · max(1, |q0_k|) [rad];
* the gradient g matches the differences of Ω where |g_k − (Ω(q0 + h_k e_k) − Ω(q0 − h_k e_k)) / 2h_k|
  ≤ :data:`TOLERANCE` · (1 + max|g|) + 4ε·max|Ω| / h_k, the last term the rounding of the quotient
  (ε the float64 epsilon, max|Ω| over the three values);
* an overridden Hessian H matches the differences of g where |H_jk − (g_j(q0 + h_k e_k) −
  g_j(q0 − h_k e_k)) / 2h_k| ≤ :data:`TOLERANCE` · (1 + max|H|) + 4ε·max|g| / h_k.

A smooth criterion passes with a margin of orders of magnitude (the differences' error is
O(h_k²) ≈ 1e-12 for a criterion whose third derivatives are of order 1); a gradient scaled by 2 or
of another function is off by the gradient's own size.
"""

from __future__ import annotations

import json

import numpy as np

from nnac.checks import real_floats, shown
from nnac.exceptions import ConfigurationError
from nnac.setup.criterion_loading import WHERE, user_error
from nnac.tasks.criteria import RedundancyCriterion

#: Relative step of the central differences: h_k = STEP · max(1, |q0_k|) [rad].
STEP = 1e-6
#: Allowed disagreement with the differences, relative to 1 + the largest entry compared.
TOLERANCE = 1e-4
_ROUNDING = 4 * np.finfo(float).eps


class _Figures:
    """Calls into one criterion, each checked, each failure one line naming ``label``."""

    def __init__(self, criterion: RedundancyCriterion, label: str, joint_names):
        self.criterion, self.label, self.names = criterion, label, list(joint_names)

    def refuse(self, message: str) -> ConfigurationError:
        return ConfigurationError(WHERE, f"{self.label}: {message}")

    def joint(self, k: int) -> str:
        return f"joint {self.names[k]!r}" if k < len(self.names) else f"joint {k}"

    def call(self, method: str, q: np.ndarray):
        try:
            return getattr(self.criterion, method)(q.copy())
        except (Exception, SystemExit) as error:
            raise self.refuse(f"{method}(q) raised {user_error(error)}") from None

    def value(self, q: np.ndarray) -> float:
        value = self.call("value", q)
        if np.ndim(value) != 0 or not np.isrealobj(value):
            raise self.refuse(f"value(q) must be a real scalar, got {shown(value)}")
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise self.refuse(f"value(q) must be a number, got {shown(value)}") from None
        if not np.isfinite(number):
            raise self.refuse(f"value(q) is {number} at q = {_rounded(q)}")
        return number

    def array(self, method: str, q: np.ndarray, shape: tuple) -> np.ndarray:
        result = self.call(method, q)

        def refused(_, reason):  # real numbers only: text, bools, complex numbers are refused
            return self.refuse(f"{method}(q) must be an array of real numbers; it {reason}")

        array = real_floats(result, method, refused).copy()  # a criterion may reuse its buffer
        if array.shape != shape:
            raise self.refuse(f"{method}(q) has shape {array.shape}, expected {shape}")
        if not np.all(np.isfinite(array)):
            raise self.refuse(f"{method}(q) is not finite at q = {_rounded(q)}: {shown(array)}")
        return array


def _rounded(q: np.ndarray) -> list:
    return np.round(q, 4).tolist()


def _overrides_hessian(criterion: RedundancyCriterion) -> bool:
    return type(criterion).hessian is not RedundancyCriterion.hessian


def check_criterion(criterion, q0: np.ndarray, joint_names=(), label: str | None = None) -> None:
    """Refuse a criterion that does not fit an arm at the start q0 [rad], (n,) (see the module
    docstring): its size, a finite real scalar value, a finite gradient of shape (n,) that matches
    central differences of the value, an overridden Hessian of shape (n, n) that matches central
    differences of the gradient, and a JSON-serialisable ``to_dict()`` (the log keeps it).

    Args:
        joint_names: The arm's joint names, to name the joint where a figure disagrees.
        label: What the criterion is called in the message (default: its class name).

    Raises:
        ConfigurationError: one line, ``strategy.criterion: LABEL: what is wrong``, with the
            joint and both numbers where a derivative disagrees.
    """
    label = label or type(criterion).__name__
    if not isinstance(criterion, RedundancyCriterion):
        raise ConfigurationError(
            WHERE, f"{label}: a {type(criterion).__name__} is not a nnac.RedundancyCriterion"
        )
    q0 = real_floats(q0, "q0").copy()
    n = q0.size
    figures = _Figures(criterion, label, joint_names)
    size = getattr(criterion, "n", None)
    if size is not None and size != n:
        raise figures.refuse(f"is defined for {size} joints but the arm has {n}")
    value = figures.value(q0)
    gradient = figures.array("gradient", q0, (n,))
    steps = STEP * np.maximum(1.0, np.abs(q0))
    differences, largest = np.empty(n), np.full(n, abs(value))
    for k in range(n):
        step = np.eye(n)[k] * steps[k]
        plus, minus = figures.value(q0 + step), figures.value(q0 - step)
        differences[k] = (plus - minus) / (2 * steps[k])
        largest[k] = max(largest[k], abs(plus), abs(minus))
    allowed = TOLERANCE * (1 + np.max(np.abs(gradient))) + _ROUNDING * largest / steps
    _refuse_disagreement(figures, gradient, differences, allowed, "gradient", "value")
    if _overrides_hessian(criterion):
        _check_hessian(figures, q0, steps)
    try:
        json.dumps(criterion.to_dict())
    except (Exception, SystemExit) as error:
        raise figures.refuse(
            f"to_dict() must give a JSON-serialisable dict (the log keeps it): {user_error(error)}"
        ) from None


def _check_hessian(figures: _Figures, q0: np.ndarray, steps: np.ndarray) -> None:
    n = q0.size
    hessian = figures.array("hessian", q0, (n, n))
    differences, largest = np.empty((n, n)), np.empty((n, n))
    for k in range(n):
        step = np.eye(n)[k] * steps[k]
        plus = figures.array("gradient", q0 + step, (n,))
        minus = figures.array("gradient", q0 - step, (n,))
        differences[:, k] = (plus - minus) / (2 * steps[k])
        largest[:, k] = np.maximum(np.abs(plus), np.abs(minus)).max() / steps[k]
    allowed = TOLERANCE * (1 + np.max(np.abs(hessian))) + _ROUNDING * largest
    _refuse_disagreement(figures, hessian, differences, allowed, "Hessian", "gradient")


def _refuse_disagreement(figures, given, differences, allowed, what: str, of: str) -> None:
    """Refuse where ``given`` is further than ``allowed`` from ``differences``, naming the entry
    furthest out (as a multiple of what it is allowed)."""
    excess = np.abs(given - differences) / allowed
    if not np.any(excess > 1.0):
        return
    index = np.unravel_index(int(np.argmax(excess)), excess.shape)
    where = (
        figures.joint(index[0])
        if len(index) == 1
        else f"row {figures.joint(index[0])}, column {figures.joint(index[1])}"
    )
    raise figures.refuse(
        f"its {what} disagrees with central differences of its {of} at q0: at {where} it gives "
        f"{given[index]:.6g}, the differences {differences[index]:.6g}: off by "
        f"{abs(given[index] - differences[index]):.3g}, more than the {allowed[index]:.2g} allowed"
    )
