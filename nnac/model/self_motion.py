"""Gravity along a redundant arm's self-motion, and where the self-motion comes to rest.

Strategy 1 applies τ = Jᵀu and nothing else: the self-motion (the joint motions that leave the tool
where it is) is not controlled at all, so gravity moves it wherever it pulls. A start posture where
gravity has no component along the self-motion (Nᵀg = 0, N a basis of the null space of J), and where
the potential energy is a minimum along it, keeps that motion small. These functions find such
postures offline, with the nominal model; the controller never sees them.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

#: Null-space gravity share (of an effort limit) at or below which a posture counts as at rest.
EQUILIBRIUM = 0.02
#: Curvature (relative to the largest) within which a self-motion direction counts as neutral.
NEUTRAL = 1e-6
#: Largest joint step of one settling step [rad].
STEP = 0.05


def null_basis(jacobian: np.ndarray) -> np.ndarray:
    """An orthonormal basis N of the null space of J (m, n), shape (n, n − m)."""
    return np.linalg.svd(jacobian)[2][jacobian.shape[0] :].T


def torque_scale(robot, gravity: np.ndarray) -> np.ndarray:
    """Each joint's effort limit, or where the URDF gives none the largest gravity torque [N·m]."""
    fallback = max(float(np.abs(gravity).max()), 1e-9)
    return np.where(np.isfinite(robot.effort_limits), robot.effort_limits, fallback)


def null_space_gravity_share(robot, basis: np.ndarray, gravity: np.ndarray) -> float:
    """The gravity torque along the self-motion, N Nᵀ g, as a share of each joint's effort limit
    (its largest entry): how hard gravity pulls strategy 1's uncontrolled self-motion."""
    return float(np.max(np.abs(basis @ (basis.T @ gravity)) / torque_scale(robot, gravity)))


def onto_tool(robot, q: np.ndarray, target: np.ndarray, iterations: int = 3) -> np.ndarray:
    """q moved by minimum-norm Newton steps until the tool is at ``target`` [m] again."""
    for _ in range(iterations):
        x, jacobian = robot.kinematics(q)
        q = q + np.linalg.pinv(jacobian) @ (target - x)
    return q


def self_motion_hessian(robot, q: np.ndarray) -> np.ndarray:
    """∂²U/∂ν² of the potential energy U along the self-motion (tool held) at a rest posture q,
    (n−m, n−m): positive definite where the rest is stable.

    With the null-space basis N and the multipliers λ = (J⁺)ᵀ g that hold the tool (g = Jᵀλ at rest),
    it is Nᵀ(∂g/∂q − Σᵢ λᵢ ∇²xᵢ)N: the gravity stiffness less the curvature of the self-motion, with
    ∂g/∂q from Pinocchio and ∇²xᵢ from the exact ∂J/∂q_k.
    """
    jacobian = robot.jacobian(q)
    basis = null_basis(jacobian)
    gravity = robot.gravity(q)
    stiffness = pin.computeGeneralizedGravityDerivatives(
        robot.model, robot.model.createData(), q
    ).reshape(robot.n, robot.n)
    multipliers = np.linalg.lstsq(jacobian.T, gravity, rcond=None)[0]
    curvature = (multipliers @ robot.jacobian_derivatives(q)).T  # Σᵢ λᵢ ∂²xᵢ/∂q∂q
    hessian = basis.T @ (stiffness - curvature) @ basis
    return 0.5 * (hessian + hessian.T)


def _stable(robot, q: np.ndarray) -> tuple[bool, np.ndarray]:
    """Whether the rest at q is a minimum along the self-motion, and the least-curved direction."""
    curvature, directions = np.linalg.eigh(self_motion_hessian(robot, q))
    stable = curvature[0] >= -NEUTRAL * max(float(np.abs(curvature).max()), 1.0)
    return bool(stable), null_basis(robot.jacobian(q)) @ directions[:, 0]


def at_rest(robot, q: np.ndarray) -> bool:
    """Whether gravity leaves the self-motion at rest at q, stably: its null-space share at most
    :data:`EQUILIBRIUM` and no falling direction (True where the arm has no self-motion)."""
    if robot.n <= robot.m:
        return True
    basis, gravity = null_basis(robot.jacobian(q)), robot.gravity(q)
    share = null_space_gravity_share(robot, basis, gravity)
    return share == 0.0 or (share <= EQUILIBRIUM and _stable(robot, q)[0])


def settle(
    robot, q: np.ndarray, low: np.ndarray, high: np.ndarray, sigma_floor: float, steps: int = 600
) -> tuple[np.ndarray, bool]:
    """Let q fall along its self-motion (tool held) to a stable minimum of potential energy.

    Each step follows −N (NᵀMN)⁻¹ Nᵀ g, the direction gravity alone accelerates the self-motion,
    by at most :data:`STEP`, then puts the tool back. Where gravity no longer pulls (null-space gravity
    share at most :data:`EQUILIBRIUM`) it checks :func:`self_motion_hessian`: a minimum is the rest
    posture (a gravity-free, flat direction counts as neutral); at a maximum or a saddle it steps off
    along the most negative curvature and falls on.

    Args:
        low, high: The box the posture must stay in [rad or m], (n,) each.
        sigma_floor: The smallest σ_min(J) it may pass [m/rad].

    Returns:
        The last posture, and whether it came to a stable rest inside the box above the floor.
    """
    if robot.n <= robot.m:
        return q, True
    target = robot.position(q)
    for _ in range(steps):
        q = onto_tool(robot, q, target)
        _, singular, right = np.linalg.svd(robot.jacobian(q))
        if np.any(q < low) or np.any(q > high) or singular[-1] < sigma_floor:
            return q, False
        basis, gravity = right[robot.m :].T, robot.gravity(q)
        share = null_space_gravity_share(robot, basis, gravity)
        if share == 0.0:
            return q, True  # gravity does not act along this self-motion at all
        if share <= EQUILIBRIUM:
            stable, step = _stable(robot, q)
            if stable:
                return q, True
        else:
            mass = robot.mass_matrix(q)
            step = -basis @ np.linalg.solve(basis.T @ mass @ basis, basis.T @ gravity)
        q = q + step * min(1.0, STEP / (np.abs(step).max() + 1e-300))
    return q, False
