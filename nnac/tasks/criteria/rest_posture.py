"""A weighted distance to a rest posture: Ω = ½ (q − q_rest)ᵀ W (q − q_rest)."""

from __future__ import annotations

import numpy as np

from nnac.exceptions import ConfigurationError
from nnac.tasks.criteria.base import RedundancyCriterion


class RestPosture(RedundancyCriterion):
    """Ω(q) = ½ (q − q_rest)ᵀ W (q − q_rest), W diagonal with positive weights.

    Args:
        rest: q_rest [rad], shape (n,).
        weights: The diagonal of W, shape (n,) or one number (default 1).

    Raises:
        ConfigurationError: a non-finite rest posture, or weights that are not positive or not n.
    """

    def __init__(self, rest, weights=1.0):
        self.rest = np.asarray(rest, dtype=float).ravel()
        if not np.all(np.isfinite(self.rest)):
            raise ConfigurationError("RestPosture.rest", f"has a non-finite entry: {self.rest}")
        self.n = self.rest.size
        weights = np.asarray(weights, dtype=float)
        if weights.ndim == 0:
            weights = np.full(self.rest.shape, float(weights))
        if weights.shape != self.rest.shape:
            raise ConfigurationError(
                "RestPosture.weights", f"expected shape {self.rest.shape}, got {weights.shape}"
            )
        if not (np.all(np.isfinite(weights)) and np.all(weights > 0)):
            raise ConfigurationError("RestPosture.weights", f"must all be > 0, got {weights}")
        self.weights = np.array(weights)
        self._hessian = np.diag(self.weights)  # constant: copied out, not rebuilt, each step

    def value(self, q: np.ndarray) -> float:
        d = q - self.rest
        return 0.5 * float(d @ (self.weights * d))

    def values(self, qs: np.ndarray) -> np.ndarray:
        d = np.asarray(qs, dtype=float) - self.rest
        return 0.5 * np.einsum("ij,ij->i", d, self.weights * d)

    def gradient(self, q: np.ndarray) -> np.ndarray:
        return self.weights * (q - self.rest)

    def hessian(self, q: np.ndarray) -> np.ndarray:
        return self._hessian.copy()

    def to_dict(self) -> dict:
        return {
            "kind": "rest_posture",
            "rest": self.rest.tolist(),
            "weights": self.weights.tolist(),
        }
