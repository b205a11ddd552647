"""Any criterion with a guard near the joint limits: Ω = Ω_base + Σᵢ κ wᵢ zᵢ³ / (6 aᵢ)."""

from __future__ import annotations

import numpy as np

from nnac._fast import guard_depths
from nnac.checks import shown
from nnac.exceptions import ConfigurationError
from nnac.tasks.criteria.base import RedundancyCriterion

#: The guard's curvature at a limit, as a multiple κ of its joint's weight: ∂²/∂qᵢ² = κ wᵢ there.
STIFFNESS = 6.0


class LimitGuard(RedundancyCriterion):
    """Ω(q) = Ω_base(q) + Σᵢ κ wᵢ zᵢ³ / (6 aᵢ),  zᵢ = max(0, aᵢ − gᵢ),  gᵢ the distance to the
    nearer of joint i's limits [rad], aᵢ = ``share`` × (uᵢ − lᵢ) the zone's width [rad].

    A rest posture alone lets a lightly weighted joint drift to its limit while the others hold;
    the guard adds nothing while every joint is more than its zone width aᵢ from its limits, then
    rises as a cubic, so Ω stays twice continuously differentiable (the h rows' J_h is continuous)
    and its curvature grows from 0 at the zone's edge to κ wᵢ at the limit: at most :data:`STIFFNESS`
    times the joint's weight, which bounds how much stiffer the h rows become there (the weights
    by inertia keep that stiffness the same for every joint, :func:`nnac.setup.tuning.inertia_weights`).

    What holds a joint off its stop is the guard's push ∂Ω/∂qᵢ = κ wᵢ zᵢ² / (2 aᵢ) against the
    base criterion's pull G along the self-motion. With the curvature bounded as above, the push at
    the limit, κ wᵢ aᵢ / 2, grows with the zone's width alone, and where push meets pull the
    curvature, √(2 κ wᵢ G / aᵢ), falls with it: a wide zone holds harder and keeps the h rows
    softer. So each zone is its share of the joint's whole range, wherever the start is. (Zones
    narrowed to stay short of a start near a limit, which the start posture search allows down to
    2 % of a range, kept a fifth of that push, less than a rest posture pulls with, and random arms
    sat on their stops.) Where the start is inside a zone the guard acts from the first step:
    h(q₀) is not the base criterion's, and the self-motion first moves that joint away from its
    limit. Joints with an infinite limit are not guarded.

    Args:
        base: The criterion guarded.
        lower, upper: The joint limits [rad], (n,) each (±inf where a joint has none).
        start: The start posture q₀ [rad], (n,): checked to be inside the limits.
        share: Each zone's width as a share of its joint's range, in (0, 0.5].
        weights: wᵢ, (n,) or one number, > 0: the guard's weight per joint (a rest posture's own
            weights by default, else 1).

    Raises:
        ConfigurationError: shapes that differ, a share outside (0, 0.5], weights not positive, a
            start outside the limits.
    """

    def __init__(self, base: RedundancyCriterion, lower, upper, start, share: float, weights=None):
        self.base = base
        self.reads_arm = base.reads_arm
        lower, upper, start = (np.asarray(v, dtype=float).ravel() for v in (lower, upper, start))
        if not lower.shape == upper.shape == start.shape:
            raise ConfigurationError(
                "LimitGuard", f"limits {lower.shape}, {upper.shape} and start {start.shape} differ"
            )
        if base.n is not None and base.n != start.size:
            raise ConfigurationError(
                "LimitGuard", f"the base criterion has {base.n} joints, the limits {start.size}"
            )
        if not 0.0 < share <= 0.5:
            raise ConfigurationError("LimitGuard.share", f"must be in (0, 0.5], got {shown(share)}")
        if np.any((start < lower) | (start > upper)):
            raise ConfigurationError("LimitGuard.start", f"is outside the limits: {start}")
        self.n, self.share = start.size, float(share)
        self.lower, self.upper, self.start = lower, upper, start
        self.weights = self._weights(base, weights)
        bounded = np.isfinite(lower) & np.isfinite(upper)
        span = np.where(bounded, upper - lower, 0.0)
        self.zones = share * span  # [rad], (n,); 0 where a joint is unbounded
        self.active = self.zones > 0
        # joint i is in a zone where |qᵢ − midᵢ| > thresholdᵢ (share ≤ 0.5: never in both zones);
        # inactive joints get a threshold no q passes, so the arithmetic needs no masks
        self._middle = 0.5 * (np.where(self.active, lower, 0.0) + np.where(self.active, upper, 0.0))
        self._threshold = np.where(self.active, 0.5 * span - self.zones, np.inf)
        self._scale = STIFFNESS * self.weights / np.where(self.active, self.zones, 1.0)
        self._depth, self._toward = np.zeros(self.n), np.zeros(self.n)

    def _weights(self, base: RedundancyCriterion, weights) -> np.ndarray:
        if weights is None:
            weights = getattr(base, "weights", 1.0)
        weights = np.asarray(weights, dtype=float)
        if weights.ndim == 0:
            weights = np.full(self.n, float(weights))
        if weights.shape != (self.n,) or not (np.all(np.isfinite(weights)) and np.all(weights > 0)):
            raise ConfigurationError(
                "LimitGuard.weights", f"must be {self.n} numbers > 0, got {weights}"
            )
        return weights

    def _depths(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """How far each joint is into its zone [rad] (≥ 0) and toward which limit (±1), or None
        where no joint is in one (the common case; one compiled pass, as this runs twice per
        control step). The arrays are scratch, overwritten by the next call."""
        q = np.ascontiguousarray(q, dtype=np.float64)
        if q.shape != (self.n,):  # the compiled pass reads n entries of each array
            raise ConfigurationError(
                "LimitGuard", f"is defined for {self.n} joints, got q of shape {q.shape}"
            )
        if not guard_depths(q, self._middle, self._threshold, self._depth, self._toward):
            return None
        return self._depth, self._toward

    def guard_values(self, qs: np.ndarray) -> np.ndarray:
        """The guard's part of Ω at each row of ``qs`` (N, n) [rad], shape (N,)."""
        excess = np.maximum(np.abs(np.asarray(qs, dtype=float) - self._middle) - self._threshold, 0)
        return (self._scale / 6.0 * excess**3).sum(axis=-1)

    def value(self, q: np.ndarray) -> float:
        value = self.base.value(q)  # the augmented task logs Ω every step: the cheap case first
        if self._depths(q) is None:
            return float(value)
        return float(value + self.guard_values(q))

    def values(self, qs: np.ndarray) -> np.ndarray:
        qs = np.asarray(qs, dtype=float)
        return self.base.values(qs) + self.guard_values(qs)

    def gradient(self, q: np.ndarray) -> np.ndarray:
        return self._guarded_gradient(self.base.gradient(q), q)

    def _guarded_gradient(self, gradient: np.ndarray, q: np.ndarray) -> np.ndarray:
        depths = self._depths(q)
        if depths is None:
            return gradient
        depth, toward = depths
        return gradient + 0.5 * self._scale * depth**2 * toward

    def hessian(self, q: np.ndarray) -> np.ndarray:
        # the base's own array is not ours to change
        return self._guarded_hessian(np.array(self.base.hessian(q), dtype=float), q)

    def _guarded_hessian(self, hessian: np.ndarray, q: np.ndarray) -> np.ndarray:
        depths = self._depths(q)
        if depths is not None:  # the diagonal as a strided view: an index array would let go of
            hessian.reshape(-1)[:: self.n + 1] += self._scale * depths[0]  # the GIL every step
        return hessian

    @property
    def exact_hessian(self) -> bool:
        """The guard's Hessian is exact; the whole one is as exact as the base's."""
        return self.base.exact_hessian

    def hessian_along(self, q: np.ndarray, directions: np.ndarray) -> np.ndarray:
        """∇²Ω(q) D, (n, r): the base's along D (its differences where it has no Hessian of its
        own) plus the guard's diagonal, exact."""
        directions = np.asarray(directions, dtype=float)
        along = np.array(self.base.hessian_along(q, directions), dtype=float)
        return self._guarded_along(along, q, directions)

    def _guarded_along(self, along: np.ndarray, q: np.ndarray, directions: np.ndarray):
        depths = self._depths(q)
        if depths is not None:
            along += (self._scale * depths[0])[:, None] * directions
        return along

    def value_at(self, arm) -> float:
        value = self.base.value_at(arm)
        if self._depths(arm.q) is None:
            return float(value)
        return float(value + self.guard_values(arm.q))

    def gradient_at(self, arm) -> np.ndarray:
        return self._guarded_gradient(np.asarray(self.base.gradient_at(arm), dtype=float), arm.q)

    def hessian_at(self, arm) -> np.ndarray:
        return self._guarded_hessian(np.array(self.base.hessian_at(arm), dtype=float), arm.q)

    def terms_at(self, arm, hessian: bool = True):
        value, gradient, base_hessian = self.base.terms_at(arm, hessian)
        depths = self._depths(arm.q)
        if depths is None:  # the base's arrays as they are: nothing here changes them
            return float(value), gradient, base_hessian
        depth, toward = depths
        gradient = gradient + 0.5 * self._scale * depth**2 * toward  # the base's are not ours
        if hessian:
            base_hessian = np.array(base_hessian, dtype=float)
            base_hessian.reshape(-1)[:: self.n + 1] += self._scale * depth
        return float(value + self.guard_values(arm.q)), gradient, base_hessian

    def hessian_along_at(self, arm, directions: np.ndarray) -> np.ndarray:
        directions = np.asarray(directions, dtype=float)
        along = np.array(self.base.hessian_along_at(arm, directions), dtype=float)
        return self._guarded_along(along, arm.q, directions)

    def to_dict(self) -> dict:
        return {
            "kind": "limit_guard",
            "base": self.base.to_dict(),
            "lower": self.lower.tolist(),
            "upper": self.upper.tolist(),
            "start": self.start.tolist(),
            "share": self.share,
            "weights": self.weights.tolist(),
        }
