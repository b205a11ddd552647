"""Strategy 2: the augmented task X = (x, h), h = Nᵀ∇Ω(q), driven to h = 0 (paper eqs. 23–31).

N ∈ R^{n×(n−m)} is an orthonormal basis of the null space of the task Jacobian J, from its SVD.
Minimising Ω under the constraint x = φ(q) requires Nᵀ∇Ω = 0 (eq. 27), so tracking h_d = 0 makes the
redundant joints minimise Ω while the tool tracks x_d. The controller of strategy 1 runs unchanged on
X with the square Jacobian J_e = [J; J_h].

Two details decide whether this works:

* **Continuity.** An SVD gives the null space up to sign (and up to a rotation when n − m > 1). Each
  new basis is aligned with the previous one by orthogonal Procrustes, N ← N·U Wᵀ with
  U Σ Wᵀ = svd(Nᵀ N_prev), so h is continuous in time. The result is polar(P N_prev), P the
  null-space projector, whichever basis the SVD gave; the control loop computes it that way, compiled
  (:mod:`nnac.tasks.null_space_kernel`), and :class:`NullSpace` remains the reference and the first step.
* **The exact J_h.** ∂N/∂q is not zero. For the aligned basis ∂N/∂q_k = −J⁺ (∂J/∂q_k) N, hence
  J_h e_k = Nᵀ ∇²Ω e_k − Nᵀ (∂J/∂q_k)ᵀ (J⁺)ᵀ ∇Ω, with ∂J/∂q_k exact from Pinocchio and J⁺ from the
  same SVD (no matrix is inverted). (The distance barriers put their witness-plane Hessian in place
  of ∇²Ω, below.)

J_h needs ∇²Ω only as Nᵀ∇²Ω = (∇²Ω N)ᵀ. A criterion without a Hessian of its own
(:attr:`~nnac.tasks.criteria.RedundancyCriterion.exact_hessian` false) is therefore differentiated
along the n − m columns of N only, 2(n − m) gradient calls a step, after the basis is known: the
transport term is computed with a zero Hessian, then (∇²Ω N)ᵀ is added.

A criterion that reads the arm (:attr:`~nnac.tasks.criteria.RedundancyCriterion.reads_arm`) is given
the :class:`~nnac.model.arm_state.ArmState` of the task's own pass of the kinematics, so its Ω, ∇Ω
and ∇²Ω cost no second pass. Its ``terms_at`` names the Hessian J_h is built from: ∇²Ω, except
for the distance barriers (``clearance``, ``self_collision``), whose exact ∇²Ω jumps where the
nearest features of two polytopes change and which give the continuous witness-plane Hessian
instead; h itself is exact (:mod:`nnac.tasks.criteria.distance_barrier`).
"""

from __future__ import annotations

import numpy as np

from nnac.checks import positive
from nnac.exceptions import ConfigurationError, SingularConfigurationError
from nnac.model.singularity import (
    SINGULAR_TOLERANCE,
    is_singular,
    refuse_singular,
    threshold_of,
)
from nnac.tasks.cartesian import CartesianTask, Task
from nnac.tasks.criteria import RedundancyCriterion
from nnac.tasks.null_space_kernel import ALIGNED, augmented_signals
from nnac.trajectories import DesiredSamples


class NullSpace:
    """An SVD of J with its null-space basis aligned to a previous one.

    Without a previous basis, a one-dimensional null space (n = m + 1) gets the orientation
    det([J; Nᵀ]) > 0, whichever sign the SVD gave: N is then the normalised cofactor vector of J
    (for two rows, J₁ × J₂), so a run's first h = Nᵀ∇Ω depends on q0 alone.

    Attributes:
        basis: N, shape (n, n − m), orthonormal, J N = 0.
        pseudo_inverse: J⁺, shape (n, m), from the same SVD.
        singular_values: Of J, shape (m,), descending.
    """

    def __init__(
        self, jacobian: np.ndarray, previous: np.ndarray | None = None, q: np.ndarray | None = None
    ):
        """Raises SingularConfigurationError if J is singular (at ``q`` [rad], named in the
        message)."""
        m = jacobian.shape[0]
        u, singular, vt = np.linalg.svd(jacobian)
        where = "" if q is None else f" at q = {np.round(q, 4).tolist()}"
        refuse_singular(singular, "AugmentedTask", f"became singular{where}",
                        "the null space, h and J_h are undefined there",
                        np.full(jacobian.shape[1], np.nan) if q is None else q)  # fmt: skip
        basis = vt[m:].T
        if previous is not None:
            overlap = basis.T @ previous
            if overlap.shape == (1, 1):  # Procrustes in one dimension is a sign
                if overlap[0, 0] < 0:
                    basis = -basis
            else:
                left, _, right_t = np.linalg.svd(overlap)
                basis = basis @ (left @ right_t)
        elif basis.shape[1] == 1 and np.linalg.det(np.vstack([jacobian, basis.T])) < 0:
            # a fixed orientation for the first basis of a one-dimensional null space
            basis = -basis
        self.basis = basis
        self.singular_values = singular
        self.pseudo_inverse = (vt[:m].T / singular) @ u.T


def criterion_h(
    criterion: RedundancyCriterion,
    basis: np.ndarray,
    q: np.ndarray,
    gradient: np.ndarray | None = None,
) -> np.ndarray:
    """h = Nᵀ∇Ω(q), shape (n − m,), for the basis N (n, n − m); ``gradient``: ∇Ω(q) if already
    computed. The task's numpy path uses it (the compiled path computes the same product)."""
    gradient = criterion.gradient(q) if gradient is None else gradient
    return basis.T @ gradient


def h_jacobian(
    criterion: RedundancyCriterion,
    null_space: NullSpace,
    jacobian_derivatives: np.ndarray,
    q: np.ndarray,
    gradient: np.ndarray | None = None,
    hessian: np.ndarray | None = None,
) -> np.ndarray:
    """J_h = ∂h/∂q for the aligned basis, shape (n − m, n).

    Args:
        jacobian_derivatives: ∂J/∂q_k for every k, shape (n, m, n).
        gradient, hessian: ∇Ω(q) and the Hessian J_h is built from (∇²Ω, or a distance barrier's
            witness plane's: ``terms_at``) if already computed.
    """
    basis = null_space.basis
    gradient = criterion.gradient(q) if gradient is None else gradient
    w = null_space.pseudo_inverse.T @ gradient  # (J⁺)ᵀ∇Ω, (m,)
    # column k of the second term is Nᵀ (∂J/∂q_k)ᵀ w; (w @ ∂J)[k] = (∂J/∂q_k)ᵀ w
    transport = (w @ jacobian_derivatives).T
    hessian = criterion.hessian(q) if hessian is None else hessian
    return basis.T @ (hessian - transport)


class AugmentedTask(Task):
    """X = (x, h), J_e = [J; J_h], X_d = (x_d, 0): the paper's strategy 2.

    The h rows are rows m..n−1 of the task (its ``tool_dimension`` is m); their gains are the
    controller's (:attr:`nnac.control.controllers.NeuralGains.h_kv` and ``h_lam``). The task is
    :class:`~nnac.tasks.cartesian.Logged`: it logs h and Ω(q).

    Args:
        cartesian: The tool task (its robot, axes and trajectory).
        criterion: Ω, the function the redundant joints minimise.
        scale: The factor c on the controlled rows, X = (x, c·h): the units of h are the criterion's,
            and c makes them commensurate with the tool rows (:mod:`nnac.setup.tuning` derives it). The
            log keeps h = Nᵀ∇Ω itself. Paper: 1.

    Raises:
        ConfigurationError: a task that is not redundant, a non-positive scale, or (at the start of
            a run) a criterion of the wrong size or with a non-finite gradient, or a singular J.
    """

    def __init__(
        self, cartesian: CartesianTask, criterion: RedundancyCriterion, scale: float = 1.0
    ):
        robot = cartesian.robot
        self.redundancy = robot.n - cartesian.dimension
        if self.redundancy < 1:
            raise ConfigurationError(
                "AugmentedTask",
                f"the task {robot.axes!r} has {cartesian.dimension} rows and the arm {robot.n} "
                "joints: there is no redundancy to resolve",
            )
        self.scale = positive(scale, "AugmentedTask.scale", "")
        self.cartesian = cartesian
        self.robot = robot
        self.criterion = criterion
        self.dimension = robot.n
        self.tool_dimension = cartesian.dimension
        self.relative_rows = cartesian.relative_rows
        self._previous: np.ndarray | None = None
        self._log = np.zeros(self.redundancy + 1)
        self._exact_hessian = bool(criterion.exact_hessian)
        self._reads_arm = bool(criterion.reads_arm)
        self._state = None  # the last evaluation's ArmState, for a criterion that reads the arm
        self._value = 0.0  # and its Ω there (terms_at gives Ω, ∇Ω and the Hessian in one call)
        self._zero_hessian = np.zeros((robot.n, robot.n))

    def reset(self, q0: np.ndarray) -> None:
        """Check the criterion and J at q0, and forget the previous null-space basis.

        Raises:
            ConfigurationError: wrong criterion size or gradient.
            SingularConfigurationError: J singular at q0, or J_e: a criterion whose h does not
                change along some self-motion (J_h N singular, :meth:`_check_self_motion`).
        """
        self.criterion.check(q0)
        _, jacobian = self.robot.kinematics(q0)
        refuse_singular(
            np.linalg.svd(jacobian, compute_uv=False), "AugmentedTask",
            f"is singular at the start q0 = {np.round(q0, 4).tolist()}",
            f"its null space is not of dimension {self.redundancy}; start from another posture",
            q0,
        )  # fmt: skip
        self._previous = None
        self._warm_up(q0)

    def _warm_up(self, q0: np.ndarray) -> None:
        """One compiled step at q0 on scratch results, so that compiling or loading it happens here
        and not in the second step of a real-time loop (seconds on a fresh install)."""
        _, j_e, basis, _ = self._evaluate(q0)  # no previous basis: the numpy path
        self._check_self_motion(j_e, basis, q0)
        self._previous = basis
        try:
            self._evaluate(q0)  # the compiled path, aligned to that basis
        finally:
            self._previous = None

    def _check_self_motion(self, j_e: np.ndarray, basis: np.ndarray, q0: np.ndarray) -> None:
        """Refuse a criterion that does not hold every self-motion at q0: J_e = [J; J_h] is
        regular iff J_h N ((n − m) × (n − m), for a J of full rank) is, and J_h N is singular
        where ∇Ω's null-space part does not change along some self-motion N v (Ω flat along it,
        as Yoshikawa's w is along a joint that only turns the tool about its own point).

        Raises:
            SingularConfigurationError: naming the joint that moves most along N v.
        """
        _, singular, vt = np.linalg.svd(j_e[self.tool_dimension :] @ basis)
        if not is_singular(singular):
            return
        direction = basis @ vt[-1]  # the self-motion along which h does not change, (n,)
        joint = self.robot.joint_names[int(np.argmax(np.abs(direction)))]
        raise SingularConfigurationError(
            "AugmentedTask",
            f"J_e = [J; J_h] is singular at the start q0 = {np.round(q0, 4).tolist()}: "
            f"the h = Nᵀ∇Ω of {_named(self.criterion)} does not change along the self-motion "
            f"that moves joint {joint!r} most (J_h N has singular values "
            f"{np.round(singular, 6).tolist()}), so nothing holds that motion; add a term that "
            "does, e.g. a rest posture",
            q0, singular, threshold_of(singular),
        )  # fmt: skip

    @property
    def trajectory(self):
        """The tool's desired trajectory (the Cartesian task's)."""
        return self.cartesian.trajectory

    def replace_trajectory(self, trajectory) -> None:
        """Follow ``trajectory`` with the tool from now on (h_d stays 0).

        Raises:
            ConfigurationError: for a trajectory of another dimension than the tool's.
        """
        self.cartesian.replace_trajectory(trajectory)

    def measure(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """X = (x, h) and J_e = [J; J_h]; advances the aligned null-space basis by one step."""
        x_e, j_e, basis, h = self._evaluate(q)
        self._previous = basis
        self._log[:-1] = h
        if self._reads_arm:
            self._log[-1] = self._value  # from the evaluation's own call
        else:
            self._log[-1] = self.criterion.value(q)
        return x_e, j_e

    def peek(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """X and J_e at q with the basis aligned to the last measured one, which is kept."""
        x_e, j_e, _, _ = self._evaluate(q)
        return x_e, j_e

    def _evaluate(self, q: np.ndarray):
        """X, J_e, the aligned basis and h at q: compiled once a previous basis exists
        (:mod:`nnac.tasks.null_space_kernel`), the numpy SVD for the first basis and where the compiled
        path declines (a singular J, raised from here with the figures; a basis that lost rank)."""
        x, jacobian, derivatives = self.robot.kinematics_and_derivatives(q)
        if self._reads_arm:
            self._state = self.robot.state_after_pass(q, x, jacobian, derivatives)
        gradient, hessian = self._criterion_terms(q)
        if self._previous is not None:
            status, x_e, j_e, basis, h = augmented_signals(
                np.ascontiguousarray(x), np.ascontiguousarray(jacobian),
                np.ascontiguousarray(derivatives), gradient, hessian,
                np.ascontiguousarray(self._previous), self.scale, SINGULAR_TOLERANCE,
            )  # fmt: skip
            if status == ALIGNED:
                self._add_projected_hessian(j_e, q, basis)
                return x_e, j_e, basis, h
        null_space = NullSpace(jacobian, self._previous, q)  # raises for a singular J
        h = criterion_h(self.criterion, null_space.basis, q, gradient)
        j_h = h_jacobian(self.criterion, null_space, derivatives, q, gradient, hessian)
        x_e = np.concatenate([x, self.scale * h])
        j_e = np.vstack([jacobian, self.scale * j_h])
        self._add_projected_hessian(j_e, q, null_space.basis)
        return x_e, j_e, null_space.basis, h

    def _add_projected_hessian(self, j_e: np.ndarray, q: np.ndarray, basis: np.ndarray) -> None:
        """Where the criterion has no Hessian of its own, J_h was computed with a zero one: add
        c·(∇²Ω N)ᵀ to the h rows of J_e (n, n) in place, from 2(n − m) gradient calls."""
        if self._exact_hessian:
            return
        if self._reads_arm:
            along = self.criterion.hessian_along_at(self._state, basis)  # (n, n − m)
        else:
            along = self.criterion.hessian_along(q, basis)
        j_e[self.tool_dimension :] += self.scale * along.T

    def _criterion_terms(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """∇Ω(q) (n,) and the Hessian J_h is built from (n, n; ``terms_at``'s for a criterion that
        reads the arm) as C-contiguous float64; zeros where the criterion has no Hessian of its
        own (:meth:`_add_projected_hessian` adds it along N).

        Raises:
            ConfigurationError: a criterion whose gradient or Hessian has the wrong shape.
        """
        n = self.dimension
        criterion, state = self.criterion, self._state
        if self._reads_arm:  # one call for Ω, ∇Ω and the Hessian: the sums and guards pass once
            self._value, raw, raw_hessian = criterion.terms_at(state, self._exact_hessian)
        else:
            raw = criterion.gradient(q)
            raw_hessian = criterion.hessian(q) if self._exact_hessian else None
        gradient = np.ascontiguousarray(raw, dtype=np.float64)
        if self._exact_hessian:
            hessian = np.ascontiguousarray(raw_hessian, dtype=np.float64)
        else:  # along the null space only, once the basis is known
            hessian = self._zero_hessian
        if gradient.shape != (n,) or hessian.shape != (n, n):
            raise ConfigurationError(
                type(self.criterion).__name__,
                f"gave a gradient of shape {gradient.shape} and a Hessian of shape "
                f"{hessian.shape} at q = {np.round(q, 4).tolist()}, expected {(n,)} and {(n, n)}",
            )
        return gradient, hessian

    def relative(self, x: np.ndarray, xd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The tool rows as the Cartesian task relates them (a pose task's orientation error);
        the h rows unchanged."""
        if not self.relative_rows:
            return x, xd
        tool = self.tool_dimension
        x_tool, xd_tool = self.cartesian.relative(x[:tool], xd[:tool])
        return np.concatenate([x_tool, x[tool:]]), np.concatenate([xd_tool, xd[tool:]])

    def desired(self, times: np.ndarray) -> DesiredSamples:
        """(x_d, 0), (ẋ_d, 0), (ẍ_d, 0): h_d = ḣ_d = ḧ_d = 0 (eq. 29)."""
        position, velocity, acceleration = self.cartesian.desired(times)
        zeros = np.zeros((len(times), self.redundancy))
        return DesiredSamples(
            np.hstack([position, zeros]),
            np.hstack([velocity, zeros]),
            np.hstack([acceleration, zeros]),
        )

    def log_fields(self) -> dict[str, int | None]:
        """h (n − m) and the criterion's value Ω(q) (a scalar)."""
        return {"h": self.redundancy, "criterion": None}

    @property
    def log_vector(self) -> np.ndarray:
        return self._log

    def to_dict(self) -> dict:
        return {
            "kind": "augmented",
            "axes": self.robot.axes,
            "orientation": self.robot.orientation,
            "trajectory": self.trajectory.to_dict(),
            "criterion": self.criterion.to_dict(),
            "scale": self.scale,
        }


def _named(criterion) -> str:
    """A criterion's class with those of the criteria it is made of, ``LimitGuard(Manipulability)``."""
    inner = [getattr(criterion, "base", None), *getattr(criterion, "terms", ())]
    parts = [_named(part) for part in inner if part is not None]
    name = type(criterion).__name__
    return f"{name}({', '.join(parts)})" if parts else name
