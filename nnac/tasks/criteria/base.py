"""The redundancy-criterion interface: Ω(q), its gradient and its Hessian.

Strategy 2 drives h = Nᵀ∇Ω(q) to zero, which makes the redundant joints minimise Ω while the tool
tracks. A criterion needs only :meth:`RedundancyCriterion.value` and
:meth:`RedundancyCriterion.gradient`; :meth:`RedundancyCriterion.hessian` defaults to central
differences of the gradient, and a subclass overrides it where it has the exact one. J_h needs the
Hessian only along the null space, ∇²Ω N (n × (n − m)), so a criterion without its own Hessian
costs the augmented task 2(n − m) gradient calls a step (:meth:`RedundancyCriterion.hessian_along`),
not the 2n of a full central-difference Hessian.

A criterion that reads the arm's kinematics (frame placements, J, ∂J/∂q, collision geometry)
subclasses :class:`~nnac.tasks.criteria.arm_criterion.ArmCriterion` instead. Every criterion also
answers the ``*_at(arm)`` methods, which take an :class:`~nnac.model.arm_state.ArmState`; a
joint-space criterion's read ``arm.q`` only, and the augmented task calls them only where
:attr:`RedundancyCriterion.reads_arm` is true, so the paper's criteria cost what they did.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from nnac.exceptions import ConfigurationError

#: Step of the finite-difference Hessian [rad].
HESSIAN_STEP = 1e-6


class RedundancyCriterion(ABC):
    """A scalar function of the joint positions that the redundant joints should minimise.

    It should be convex (at least where the arm works) so that h = Nᵀ∇Ω = 0 marks its minimum on the
    self-motion manifold. Attributes:

        n: The number of joints it is defined for, or None if it takes any.
    """

    n: int | None = None
    #: Whether the criterion reads the arm's kinematics (:class:`ArmCriterion`): the augmented task
    #: then hands it the :class:`~nnac.model.arm_state.ArmState` of its own pass.
    reads_arm: bool = False

    @abstractmethod
    def value(self, q: np.ndarray) -> float:
        """Ω(q) [-] for joint positions q [rad], shape (n,)."""

    @abstractmethod
    def gradient(self, q: np.ndarray) -> np.ndarray:
        """∇Ω(q), shape (n,)."""

    def values(self, qs: np.ndarray) -> np.ndarray:
        """Ω at each row of ``qs`` (N, n) [rad], shape (N,): :meth:`value` row by row unless
        overridden (a criterion that can evaluate a whole run at once overrides it)."""
        return np.array([self.value(q) for q in np.asarray(qs, dtype=float)], dtype=float)

    def hessian(self, q: np.ndarray) -> np.ndarray:
        """∇²Ω(q), shape (n, n): central differences of :meth:`gradient` unless overridden."""
        q = np.asarray(q, dtype=float)
        columns = []
        for k in range(q.size):
            dq = np.zeros_like(q)
            dq[k] = HESSIAN_STEP
            columns.append((self.gradient(q + dq) - self.gradient(q - dq)) / (2 * HESSIAN_STEP))
        hessian = np.stack(columns, axis=1)
        return 0.5 * (hessian + hessian.T)

    @property
    def exact_hessian(self) -> bool:
        """Whether :meth:`hessian` is the criterion's own, not central differences of the gradient."""
        return type(self).hessian is not RedundancyCriterion.hessian

    def hessian_along(self, q: np.ndarray, directions: np.ndarray) -> np.ndarray:
        """∇²Ω(q) D for the columns of D (n, r), shape (n, r): the Hessian times D where the
        criterion has its own (:attr:`exact_hessian`), else central differences of the gradient
        along each column, 2r gradient calls (steps of :data:`HESSIAN_STEP` times each column)."""
        q = np.asarray(q, dtype=float)
        directions = np.asarray(directions, dtype=float)
        if self.exact_hessian:
            return np.asarray(self.hessian(q), dtype=float) @ directions
        along = np.empty(directions.shape)
        for a in range(directions.shape[1]):
            step = HESSIAN_STEP * directions[:, a]
            plus = np.asarray(self.gradient(q + step), dtype=float)
            minus = np.asarray(self.gradient(q - step), dtype=float)
            along[:, a] = (plus - minus) / (2 * HESSIAN_STEP)
        return along

    def value_at(self, arm) -> float:
        """Ω at the :class:`~nnac.model.arm_state.ArmState` ``arm``: :meth:`value` of ``arm.q``."""
        return self.value(arm.q)

    def gradient_at(self, arm) -> np.ndarray:
        """∇Ω at ``arm``, (n,): :meth:`gradient` of ``arm.q``."""
        return self.gradient(arm.q)

    def hessian_at(self, arm) -> np.ndarray:
        """∇²Ω at ``arm``, (n, n): :meth:`hessian` of ``arm.q``."""
        return self.hessian(arm.q)

    def hessian_along_at(self, arm, directions: np.ndarray) -> np.ndarray:
        """∇²Ω D at ``arm``, (n, r): :meth:`hessian_along` of ``arm.q``."""
        return self.hessian_along(arm.q, directions)

    def terms_at(self, arm, hessian: bool = True):
        """Ω, ∇Ω (n,) and the Hessian (n, n) J_h is built from (None unless ``hessian``) at
        ``arm`` in one call: the ``*_at`` methods' figures, ∇²Ω unless the criterion says
        otherwise (a distance barrier gives its witness plane's, continuous where the exact one
        jumps: :mod:`nnac.tasks.criteria.distance_barrier`); a criterion made of others (a sum, a
        guard) passes once, and one that computes all three together computes them once."""
        return (self.value_at(arm), self.gradient_at(arm),
                self.hessian_at(arm) if hessian else None)  # fmt: skip

    def check(self, q: np.ndarray) -> None:
        """Check that this criterion fits an arm at q: its size, and a finite gradient of shape (n,).

        Raises:
            ConfigurationError: naming the criterion and what is wrong.
        """
        q = np.asarray(q, dtype=float)
        name = type(self).__name__
        if self.n is not None and self.n != q.size:
            raise ConfigurationError(
                name, f"is defined for {self.n} joints but the robot has {q.size}"
            )
        gradient = np.asarray(self.gradient(q))
        if gradient.shape != q.shape:
            raise ConfigurationError(
                name, f"gradient has shape {gradient.shape}, expected {q.shape}"
            )
        if not np.all(np.isfinite(gradient)):
            raise ConfigurationError(name, f"gradient is not finite at q = {q}: {gradient}")
        hessian = np.asarray(self.hessian(q))
        if hessian.shape != (q.size, q.size):
            raise ConfigurationError(
                name, f"Hessian has shape {hessian.shape}, expected {(q.size, q.size)}"
            )

    def to_dict(self) -> dict:
        """A JSON-serialisable description for logs."""
        return {"kind": type(self).__name__}
