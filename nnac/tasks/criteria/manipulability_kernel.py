"""The manipulability criterion's Ω, ∇Ω and ∇²Ω in one compiled call (the control hot path).

:class:`~nnac.tasks.criteria.manipulability.Manipulability` asks for them every control step. At
n = 7 the Hessian is a few thousand multiplications, but written with numpy it is some thirty calls
of a few microseconds each (``np.cross`` alone costs 20 µs), several times the rest of the step; in
plain loops, compiled, it costs a few microseconds. The equations are those of
:meth:`Manipulability.reference_terms <nnac.tasks.criteria.manipulability.Manipulability.reference_terms>`,
the readable numpy version (with Pinocchio's ∂J/∂q and
:func:`~nnac.model.arm_state.point_second_derivatives`), which the tests hold this kernel to.

With J_p (p, n) the task's position rows, A = J_p J_pᵀ, J⁺ = J_pᵀA⁻¹, R = J⁺J_p and J_k = ∂J_p/∂q_k:

    Ω = −½ log det A,   ∂Ω/∂q_k = −tr(J⁺ J_k),
    ∂²Ω/∂q_k∂q_l = −tr(J⁺ J_kl) − tr(J_k (I − R) J_lᵀ A⁻¹) + tr(J_k J⁺ J_l J⁺),

the derivatives of the tool's position Jacobian from the serial chain's rule (ω_j the joint axes,
zero for a prismatic joint; "j ≺ k": j precedes k on the chain): ∂J_k/∂q_i = ω_i × J_k if i ≺ k,
ω_k × J_i if k ≼ i; ∂ω_j/∂q_i = ω_i × ω_j if i ≺ j, else 0; and their derivatives once more.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: Status: Ω, ∇Ω and ∇²Ω are valid.
REGULAR = 0
#: J_p J_pᵀ is not positive definite (a Cholesky pivot ≤ 0): J_p has lost rank, w = 0.
SINGULAR = 1


@njit(cache=True, inline="always")
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(cache=True)
def _inverse_gram(jp):
    """log det A and A⁻¹ for A = J_p J_pᵀ (p, p) by Cholesky; status SINGULAR at a pivot ≤ 0."""
    p, n = jp.shape
    gram = np.zeros((p, p))
    for a in range(p):
        for b in range(p):
            for k in range(n):
                gram[a, b] += jp[a, k] * jp[b, k]
    lower = np.zeros((p, p))
    log_det = 0.0
    for j in range(p):
        pivot = gram[j, j]
        for t in range(j):
            pivot -= lower[j, t] ** 2
        if not pivot > 0.0:
            return SINGULAR, 0.0, gram
        lower[j, j] = math.sqrt(pivot)
        log_det += math.log(pivot)
        for i in range(j + 1, p):
            entry = gram[i, j]
            for t in range(j):
                entry -= lower[i, t] * lower[j, t]
            lower[i, j] = entry / lower[j, j]
    inverse_lower = np.zeros((p, p))  # L⁻¹, lower triangular
    for j in range(p):
        inverse_lower[j, j] = 1.0 / lower[j, j]
        for i in range(j + 1, p):
            entry = 0.0
            for t in range(j, i):
                entry -= lower[i, t] * inverse_lower[t, j]
            inverse_lower[i, j] = entry / lower[i, i]
    inverse = np.zeros((p, p))  # A⁻¹ = L⁻ᵀ L⁻¹
    for a in range(p):
        for b in range(p):
            for t in range(max(a, b), p):
                inverse[a, b] += inverse_lower[t, a] * inverse_lower[t, b]
    return REGULAR, log_det, inverse


@njit(cache=True)
def manipulability_terms(position, axes, ancestry, rows):
    """Ω = −½ log det(J_p J_pᵀ), ∇Ω (n,) and ∇²Ω (n, n) of the task's position rows.

    Args:
        position: The tool's position Jacobian, all three rows (3, n) [m/rad], world axes.
        axes: ω_k (3, n), joint k's unit axis in world axes, zero for a prismatic joint.
        ancestry: A[j, k] true where joint j strictly precedes joint k, (n, n) bool.
        rows: The task's position rows among x, y, z, (p,) integers, p ≤ 3.

    Returns:
        (status, Ω, ∇Ω, ∇²Ω): :data:`REGULAR`, or :data:`SINGULAR` (Ω = +∞, the others NaN).
    """
    n, p = position.shape[1], rows.size
    jp = np.empty((p, n))
    for a in range(p):
        jp[a] = position[rows[a]]
    status, log_det, inverse = _inverse_gram(jp)
    if status != REGULAR:
        return status, math.inf, np.full(n, np.nan), np.full((n, n), np.nan)
    plus = np.zeros((n, p))  # J⁺ = J_pᵀ A⁻¹
    for k in range(n):
        for a in range(p):
            for b in range(p):
                plus[k, a] += jp[b, k] * inverse[b, a]
    # first[i, k] = ∂J_k/∂q_i (n, n, 3), all three rows; turned[i, j] = ∂ω_j/∂q_i
    first = np.zeros((n, n, 3))
    turned = np.zeros((n, n, 3))
    for i in range(n):
        w0, w1, w2 = axes[0, i], axes[1, i], axes[2, i]
        for k in range(n):
            if ancestry[i, k]:
                moved = _cross(w0, w1, w2, position[0, k], position[1, k], position[2, k])
                axis = _cross(w0, w1, w2, axes[0, k], axes[1, k], axes[2, k])
                turned[i, k, 0], turned[i, k, 1], turned[i, k, 2] = axis
            elif i == k or ancestry[k, i]:
                moved = _cross(axes[0, k], axes[1, k], axes[2, k], position[0, i], position[1, i],
                           position[2, i])  # fmt: skip
            else:
                continue
            first[i, k, 0], first[i, k, 1], first[i, k, 2] = moved
    task_first = np.empty((n, p, n))  # ∂J_p/∂q_i, the task's rows
    for i in range(n):
        for a in range(p):
            for k in range(n):
                task_first[i, a, k] = first[i, k, rows[a]]
    lifted = np.zeros((n, 3))  # J⁺'s rows placed on the x, y, z rows they stand for
    for k in range(n):
        for a in range(p):
            lifted[k, rows[a]] = plus[k, a]
    gradient = np.zeros(n)
    for i in range(n):
        for a in range(p):
            for k in range(n):
                gradient[i] -= plus[k, a] * task_first[i, a, k]
    hessian = np.zeros((n, n))
    # −tr(J⁺ J_ij) = −Σ_k J⁺'s row k · ∂²J_k/∂q_i∂q_j
    for i in range(n):
        for j in range(i, n):
            total = 0.0
            for k in range(n):
                if ancestry[j, k]:  # (∂_i ω_j) × J_k + ω_j × ∂_i J_k
                    d = turned[i, j]
                    turn = _cross(d[0], d[1], d[2], position[0, k], position[1, k], position[2, k])
                    move = _cross(axes[0, j], axes[1, j], axes[2, j], first[i, k, 0],
                               first[i, k, 1], first[i, k, 2])  # fmt: skip
                elif j == k or ancestry[k, j]:  # (∂_i ω_k) × J_j + ω_k × ∂_i J_j
                    d = turned[i, k]
                    turn = _cross(d[0], d[1], d[2], position[0, j], position[1, j], position[2, j])
                    move = _cross(axes[0, k], axes[1, k], axes[2, k], first[i, j, 0],
                               first[i, j, 1], first[i, j, 2])  # fmt: skip
                else:
                    continue
                for c in range(3):
                    total += lifted[k, c] * (turn[c] + move[c])
            hessian[i, j] = -total
    # − tr(J_k (I − R) J_lᵀ A⁻¹) + tr(J_k J⁺ J_l J⁺)
    projector = np.eye(n)  # I − R = I − J⁺J_p
    for s in range(n):
        for t in range(n):
            for a in range(p):
                projector[s, t] -= plus[s, a] * jp[a, t]
    pushed = np.zeros((n, p, n))  # J_k (I − R)
    pulled = np.zeros((n, p, n))  # A⁻¹ J_l
    through = np.zeros((n, p, p))  # J_k J⁺
    for k in range(n):
        for a in range(p):
            for t in range(n):
                for s in range(n):
                    pushed[k, a, t] += task_first[k, a, s] * projector[s, t]
                for b in range(p):
                    pulled[k, a, t] += inverse[a, b] * task_first[k, b, t]
                    through[k, a, b] += task_first[k, a, t] * plus[t, b]
    for k in range(n):
        for j in range(k, n):
            total = 0.0
            for a in range(p):
                for t in range(n):
                    total -= pushed[k, a, t] * pulled[j, a, t]
                for b in range(p):
                    total += through[k, a, b] * through[j, b, a]
            hessian[k, j] += total
    for k in range(n):
        for j in range(k):
            hessian[k, j] = hessian[j, k]
    return REGULAR, -0.5 * log_det, gradient, hessian
