"""Strategy 2's per-step algebra, compiled: the aligned null-space basis, h and J_h in one call.

:class:`nnac.tasks.augmented.NullSpace` takes a full SVD of J and then a second SVD to align the new basis
with the previous one (orthogonal Procrustes). The aligned basis does not depend on which basis of
the null space the first SVD returned: with P = I − J⁺J the projector onto the null space,

    N = polar(P N_prev) = P N_prev (N_prevᵀ P N_prev)^(−1/2),

which is exactly B·U Wᵀ for any orthonormal basis B and U Σ Wᵀ = svd(Bᵀ N_prev). So a step needs
only the row space of J, which a one-sided (Hestenes) Jacobi SVD of Jᵀ gives to full relative
accuracy, and the inverse square root of a small (n − m)² matrix, which a cyclic Jacobi
eigen-decomposition gives. Nothing here needs LAPACK, and nothing is inverted but singular values
(each checked against the same tolerance as :class:`~nnac.tasks.augmented.NullSpace`).

:func:`aligned_rows` returns a status instead of raising: the caller falls back to the numpy path
(which raises with the full message) for a singular J, and for a null space that turned so far in
one step that P N_prev lost rank (the Procrustes problem then has no unique answer).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: aligned_rows status: the basis, h and J_h are valid.
ALIGNED = 0
#: J's smallest singular value is below the tolerance relative to its largest.
SINGULAR = 1
#: P N_prev lost rank: the null space turned (almost) orthogonal to the previous basis.
DEGENERATE = 2

#: A Jacobi rotation is skipped once the pair's cosine is below this (a few ulps).
_ORTHOGONAL = 1e-15
#: Sweeps after which a Jacobi iteration stops whatever its state (it converges in 5–10).
_SWEEPS = 60
#: Smallest eigenvalue of (P N_prev)ᵀ(P N_prev) accepted (1 for a null space that did not turn).
_RANK = 1e-12


@njit(cache=True)
def _rotate(a, p, q, c, s):
    """Columns p, q of ``a`` ← (c a_p − s a_q, s a_p + c a_q), in place."""
    for i in range(a.shape[0]):
        ap, aq = a[i, p], a[i, q]
        a[i, p] = c * ap - s * aq
        a[i, q] = s * ap + c * aq


@njit(cache=True)
def _jacobi_rotation(alpha, beta, gamma):
    """(c, s) of the rotation that makes two columns with squared norms α, β and product γ
    orthogonal (Golub & Van Loan, alg. 8.6.1, the smaller of the two angles)."""
    zeta = (beta - alpha) / (2.0 * gamma)
    t = (1.0 if zeta >= 0.0 else -1.0) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
    c = 1.0 / math.sqrt(1.0 + t * t)
    return c, c * t


@njit(cache=True)
def row_space(jacobian):
    """One-sided Jacobi SVD of Jᵀ: (U, σ, V) with J = V diag(σ) Uᵀ.

    U (n, m) has orthonormal columns spanning J's row space, σ (m,) are J's singular values (in no
    particular order), V (m, m) is orthogonal. A zero singular value leaves its column of U zero.
    """
    n, m = jacobian.shape[1], jacobian.shape[0]
    a = jacobian.T.copy()
    v = np.eye(m)
    for _ in range(_SWEEPS):
        rotated = False
        for p in range(m - 1):
            for q in range(p + 1, m):
                alpha, beta, gamma = 0.0, 0.0, 0.0
                for i in range(n):
                    alpha += a[i, p] * a[i, p]
                    beta += a[i, q] * a[i, q]
                    gamma += a[i, p] * a[i, q]
                if gamma == 0.0 or abs(gamma) <= _ORTHOGONAL * math.sqrt(alpha * beta):
                    continue
                rotated = True
                c, s = _jacobi_rotation(alpha, beta, gamma)
                _rotate(a, p, q, c, s)
                _rotate(v, p, q, c, s)
        if not rotated:
            break
    sigma = np.empty(m)
    for j in range(m):
        norm = 0.0
        for i in range(n):
            norm += a[i, j] * a[i, j]
        sigma[j] = math.sqrt(norm)
        if sigma[j] > 0.0:
            for i in range(n):
                a[i, j] /= sigma[j]
    return a, sigma, v


@njit(cache=True)
def symmetric_eigen(matrix):
    """Cyclic Jacobi eigen-decomposition of a symmetric (r, r) matrix: (λ (r,), E (r, r)) with
    matrix = E diag(λ) Eᵀ."""
    r = matrix.shape[0]
    a = matrix.copy()
    e = np.eye(r)
    for _ in range(_SWEEPS):
        rotated = False
        for p in range(r - 1):
            for q in range(p + 1, r):
                apq = a[p, q]
                if apq == 0.0 or abs(apq) <= _ORTHOGONAL * math.sqrt(abs(a[p, p] * a[q, q])):
                    continue
                rotated = True
                theta = (a[q, q] - a[p, p]) / (2.0 * apq)
                t = (1.0 if theta >= 0.0 else -1.0) / (abs(theta) + math.sqrt(1.0 + theta * theta))
                c = 1.0 / math.sqrt(1.0 + t * t)
                s = c * t
                # a ← Gᵀ a G with G the rotation in the (p, q) plane
                _rotate(a, p, q, c, s)
                for j in range(r):
                    ap, aq = a[p, j], a[q, j]
                    a[p, j] = c * ap - s * aq
                    a[q, j] = s * ap + c * aq
                _rotate(e, p, q, c, s)
        if not rotated:
            break
    values = np.empty(r)
    for i in range(r):
        values[i] = a[i, i]
    return values, e


@njit(cache=True)
def _product(a, b, transpose_a):
    """a @ b, or aᵀ @ b, as loops (numba's matrix product would need SciPy's BLAS)."""
    rows = a.shape[1] if transpose_a else a.shape[0]
    inner = a.shape[0] if transpose_a else a.shape[1]
    out = np.zeros((rows, b.shape[1]))
    for i in range(rows):
        for k in range(inner):
            aik = a[k, i] if transpose_a else a[i, k]
            for j in range(b.shape[1]):
                out[i, j] += aik * b[k, j]
    return out


@njit(cache=True)
def _aligned_basis(row_basis, previous):
    """polar(P N_prev) with P = I − U Uᵀ; (basis (n, r), ok)."""
    r = previous.shape[1]
    projected = previous - _product(row_basis, _product(row_basis, previous, True), False)
    gram = _product(projected, projected, True)
    if r == 1:
        if not gram[0, 0] > _RANK:
            return projected, False
        return projected / math.sqrt(gram[0, 0]), True
    values, vectors = symmetric_eigen(gram)
    for i in range(r):
        if not values[i] > _RANK:
            return projected, False
    inverse_root = np.zeros((r, r))
    for i in range(r):
        for j in range(r):
            total = 0.0
            for k in range(r):
                total += vectors[i, k] * vectors[j, k] / math.sqrt(values[k])
            inverse_root[i, j] = total
    return _product(projected, inverse_root, False), True


@njit(cache=True)
def aligned_rows(jacobian, derivatives, gradient, hessian, previous, tolerance):
    """The aligned basis, h = Nᵀ∇Ω and J_h = Nᵀ(∇²Ω − [(∂J/∂q_k)ᵀ(J⁺)ᵀ∇Ω]_k) in one pass.

    Args:
        jacobian: J, (m, n).  derivatives: ∂J/∂q_k for every k, (n, m, n).
        gradient: ∇Ω, (n,).  hessian: ∇²Ω, (n, n).  previous: the last basis, (n, n − m).
        tolerance: σ_min/σ_max below which J counts as singular.

    Returns:
        (status, basis (n, n − m), h (n − m,), J_h (n − m, n)); only status is meaningful unless it
        is :data:`ALIGNED`.
    """
    n, m = jacobian.shape[1], jacobian.shape[0]
    r = n - m
    h = np.zeros(r)
    j_h = np.zeros((r, n))
    row_basis, sigma, v = row_space(jacobian)
    if not sigma.min() >= tolerance * max(sigma.max(), 1e-300):
        return SINGULAR, previous.copy(), h, j_h
    basis, ok = _aligned_basis(row_basis, previous)
    if not ok:
        return DEGENERATE, basis, h, j_h
    # w = (J⁺)ᵀ∇Ω = V diag(1/σ) Uᵀ∇Ω
    scaled = np.zeros(m)
    for j in range(m):
        for i in range(n):
            scaled[j] += row_basis[i, j] * gradient[i]
        scaled[j] /= sigma[j]
    w = np.zeros(m)
    for i in range(m):
        for j in range(m):
            w[i] += v[i, j] * scaled[j]
    # J_h = Nᵀ(∇²Ω − T), column k of T being (∂J/∂q_k)ᵀ w
    reduced = hessian.copy()
    for k in range(n):
        for j in range(m):
            for i in range(n):
                reduced[i, k] -= derivatives[k, j, i] * w[j]
    for a in range(r):
        for i in range(n):
            h[a] += basis[i, a] * gradient[i]
            for k in range(n):
                j_h[a, k] += basis[i, a] * reduced[i, k]
    return ALIGNED, basis, h, j_h


@njit(cache=True)
def augmented_signals(x, jacobian, derivatives, gradient, hessian, previous, scale, tolerance):
    """:func:`aligned_rows`, then X = (x, c·h) (n,) and J_e = [J; c·J_h] (n, n) stacked.

    Returns:
        (status, X, J_e, basis, h): h is Nᵀ∇Ω unscaled (what the log keeps).
    """
    status, basis, h, j_h = aligned_rows(jacobian, derivatives, gradient, hessian, previous,
                                         tolerance)  # fmt: skip
    m, n = jacobian.shape
    x_e = np.empty(n)
    j_e = np.empty((n, n))
    for i in range(m):
        x_e[i] = x[i]
        for k in range(n):
            j_e[i, k] = jacobian[i, k]
    for a in range(n - m):
        x_e[m + a] = scale * h[a]
        for k in range(n):
            j_e[m + a, k] = scale * j_h[a, k]
    return status, x_e, j_e, basis, h
