"""A weighted sum of criteria: Ω = Σᵢ wᵢ Ωᵢ (``rest_posture+clearance``)."""

from __future__ import annotations

import numpy as np

from nnac.exceptions import ConfigurationError
from nnac.tasks.criteria.base import RedundancyCriterion


class WeightedSum(RedundancyCriterion):
    """Ω(q) = Σᵢ wᵢ Ωᵢ(q), with its gradient and Hessian the same sums.

    It reads the arm where any term does, and its Hessian is exact where every term's is; otherwise
    the augmented task asks each term for its Hessian along the null space, so an exact term stays
    exact and only the others are differenced.

    Args:
        terms: The criteria Ωᵢ, at least one, all of the same size.
        weights: wᵢ > 0, one per term (default 1 each), kept as ``term_weights`` (a guard on top
            takes a rest posture's ``weights`` for its own, not these).

    Raises:
        ConfigurationError: no term, weights that are not positive or not one per term, or terms
            defined for different numbers of joints.
    """

    def __init__(self, terms, weights=None):
        self.terms = tuple(terms)
        if not self.terms:
            raise ConfigurationError("criterion", "a sum of criteria needs at least one term")
        weights = [1.0] * len(self.terms) if weights is None else [float(w) for w in weights]
        if len(weights) != len(self.terms) or not all(np.isfinite(w) and w > 0 for w in weights):
            raise ConfigurationError(
                "criterion", f"a sum needs one weight > 0 per term, got {weights}"
            )
        self.term_weights = tuple(weights)
        sizes = {term.n for term in self.terms if term.n is not None}
        if len(sizes) > 1:
            raise ConfigurationError(
                "criterion", f"the terms of a sum are defined for different joints: {sorted(sizes)}"
            )
        self.n = sizes.pop() if sizes else None
        self.reads_arm = any(term.reads_arm for term in self.terms)

    @property
    def exact_hessian(self) -> bool:
        """Whether every term's Hessian is its own."""
        return all(term.exact_hessian for term in self.terms)

    def _sum(self, parts) -> np.ndarray:
        """Σ wᵢ partᵢ in an array of its own (never a term's), added in place: it runs three times
        a control step."""
        total = None
        for weight, part in zip(self.term_weights, parts, strict=True):
            if total is None:
                total = np.array(part, dtype=float)
                if weight != 1.0:
                    total *= weight
            elif weight == 1.0:
                total += part
            else:
                total += weight * np.asarray(part, dtype=float)
        return total

    def value(self, q: np.ndarray) -> float:
        return float(self._sum(term.value(q) for term in self.terms))

    def values(self, qs: np.ndarray) -> np.ndarray:
        return self._sum(term.values(qs) for term in self.terms)

    def gradient(self, q: np.ndarray) -> np.ndarray:
        return self._sum(term.gradient(q) for term in self.terms)

    def hessian(self, q: np.ndarray) -> np.ndarray:
        return self._sum(term.hessian(q) for term in self.terms)

    def hessian_along(self, q: np.ndarray, directions: np.ndarray) -> np.ndarray:
        return self._sum(term.hessian_along(q, directions) for term in self.terms)

    def value_at(self, arm) -> float:
        return float(self._sum(term.value_at(arm) for term in self.terms))

    def gradient_at(self, arm) -> np.ndarray:
        return self._sum(term.gradient_at(arm) for term in self.terms)

    def hessian_at(self, arm) -> np.ndarray:
        return self._sum(term.hessian_at(arm) for term in self.terms)

    def terms_at(self, arm, hessian: bool = True):
        value, gradient, total = 0.0, None, None
        for weight, term in zip(self.term_weights, self.terms, strict=True):
            v, g, h = term.terms_at(arm, hessian)
            value += weight * float(v)
            if gradient is None:  # arrays of the sum's own, then added in place
                gradient = np.array(g, dtype=float)
                total = np.array(h, dtype=float) if hessian else None
                if weight != 1.0:
                    gradient *= weight
                    if hessian:
                        total *= weight
            elif weight == 1.0:
                gradient += g
                if hessian:
                    total += h
            else:
                gradient += weight * np.asarray(g, dtype=float)
                if hessian:
                    total += weight * np.asarray(h, dtype=float)
        return value, gradient, total

    def hessian_along_at(self, arm, directions: np.ndarray) -> np.ndarray:
        return self._sum(term.hessian_along_at(arm, directions) for term in self.terms)

    def to_dict(self) -> dict:
        return {
            "kind": "weighted_sum",
            "terms": [term.to_dict() for term in self.terms],
            "weights": list(self.term_weights),
        }
