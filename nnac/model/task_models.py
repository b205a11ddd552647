"""The arm's dynamics in task coordinates: the paper's Cartesian model and Khatib's operational-space model.

Ground truth, from the URDF's model: what the diagnostics, the baselines and the offline tuning use,
never the neural controller. ``robot`` below is anything with ``jacobian``, ``mass_matrix``,
``coriolis_matrix``, ``jacobian_time_derivative`` and ``bias_torque``: a
:class:`~nnac.model.ground_truth.GroundTruth` or a :class:`~nnac.model.robot.Robot`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nnac.exceptions import ConfigurationError, SingularConfigurationError

#: The condition number of J above which :func:`cartesian_model` calls J singular [-].
CONDITION_LIMIT = 1e12


@dataclass(frozen=True)
class CartesianModel:
    """The arm's dynamics in task coordinates, paper eq. 4: M* ẍ + C* ẋ + H* = τ*, τ = Jᵀ τ*.

    Defined where the task Jacobian is square and regular.

    Attributes:
        inertia: M* = J⁻ᵀ M J⁻¹, shape (m, m), symmetric positive definite.
        coriolis: C* = J⁻ᵀ (C − M J⁻¹ J̇) J⁻¹, shape (m, m); Ṁ* − 2C* is skew.
        bias: H* = J⁻ᵀ H with H = g + friction, shape (m,).
    """

    inertia: np.ndarray
    coriolis: np.ndarray
    bias: np.ndarray


@dataclass(frozen=True)
class OperationalSpaceModel:
    """Khatib's operational-space model of a (possibly redundant) arm: Λ ẍ + μ + p = F.

    Attributes:
        inertia: Λ = (J M⁻¹ Jᵀ)⁻¹, shape (m, m).
        coriolis: μ = J̄ᵀ C q̇ − Λ J̇ q̇, shape (m,), with J̄ = M⁻¹ Jᵀ Λ.
        bias: p = J̄ᵀ H with H = g + friction, shape (m,).
    """

    inertia: np.ndarray
    coriolis: np.ndarray
    bias: np.ndarray


def task_space_inertia(mass: np.ndarray, jacobian: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Khatib's task inertia Λ = (J M⁻¹ Jᵀ)⁻¹ and the transposed dynamically consistent inverse
    J̄ᵀ = Λ J M⁻¹, the one home of both formulas.

    Args:
        mass: M(q) [kg·m²], (n, n).  jacobian: J [m/rad], (k, n), of full row rank.

    Returns:
        Λ [kg], (k, k), symmetric (J M⁻¹ Jᵀ is symmetrised before it is inverted), and J̄ᵀ, (k, n).

    Raises:
        numpy.linalg.LinAlgError: for a J of lower rank (a singular J M⁻¹ Jᵀ).
    """
    m_inv_jt = np.linalg.solve(mass, jacobian.T)
    mobility = jacobian @ m_inv_jt
    inertia = np.linalg.inv(0.5 * (mobility + mobility.T))
    return inertia, inertia @ m_inv_jt.T


def cartesian_model(robot, q: np.ndarray, qd: np.ndarray) -> CartesianModel:
    """The paper's Cartesian model M*, C*, H* (eq. 4); needs a square, regular J.

    Raises:
        ConfigurationError: if J is not square.
        SingularConfigurationError: if J is singular at q (condition number over
            :data:`CONDITION_LIMIT`).
    """
    jacobian = robot.jacobian(q)
    if jacobian.shape[0] != jacobian.shape[1]:
        raise ConfigurationError(
            "cartesian_model",
            f"needs a square Jacobian, this task's is {jacobian.shape}; use "
            "operational_space_model for a redundant arm",
        )
    if np.linalg.cond(jacobian) > CONDITION_LIMIT:
        singular = np.linalg.svd(jacobian, compute_uv=False)
        raise SingularConfigurationError(
            "cartesian_model",
            f"J is singular at q = {q}",
            q,
            singular,
            singular[0] / CONDITION_LIMIT,
        )
    j_inv = np.linalg.inv(jacobian)
    mass = robot.mass_matrix(q)
    coriolis = robot.coriolis_matrix(q, qd)
    j_dot = robot.jacobian_time_derivative(q, qd)
    inertia = j_inv.T @ mass @ j_inv
    return CartesianModel(
        inertia=0.5 * (inertia + inertia.T),
        coriolis=j_inv.T @ (coriolis - mass @ j_inv @ j_dot) @ j_inv,
        bias=j_inv.T @ robot.bias_torque(q, qd),
    )


def operational_space_model(robot, q: np.ndarray, qd: np.ndarray) -> OperationalSpaceModel:
    """Khatib's operational-space model Λ, μ, p of the task (any J of full row rank)."""
    inertia, j_bar_t = task_space_inertia(robot.mass_matrix(q), robot.jacobian(q))
    coriolis_torque = robot.coriolis_matrix(q, qd) @ qd
    j_dot_qd = robot.jacobian_time_derivative(q, qd) @ qd
    return OperationalSpaceModel(
        inertia=inertia,
        coriolis=j_bar_t @ coriolis_torque - inertia @ j_dot_qd,
        bias=j_bar_t @ robot.bias_torque(q, qd),
    )
