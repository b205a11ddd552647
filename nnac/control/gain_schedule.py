"""The h rows' K_v, lowered along a run where J_h grows stiffer than the gains were derived for.

Strategy 2's h rows are tuned at the start (:mod:`nnac.setup.tuning`): their K_v is set so that
the loop's fastest damping rate λ is within λ·dt = 0.5 there. J_h does not stay as it was at the
start: a distance barrier's curvature (``clearance``, ``self_collision``) adds φ''(d) Nᵀ∇d ∇dᵀ to
it as a link nears an obstacle, and the limit guard adds its own near a stop. With K_v held, λ·dt
climbed past the digital limit of 2 on arms whose self-motion moves a link fast toward an
obstacle, and the run diverged.

So each h row i is given, at every step,

    K_v,i(t) = clip(L / a_i(q) − r(t), 0, K_v,i),   a_i = J_h,i(q) M₀⁻¹ J_h,iᵀ(q),
    r(t) = K_θ(‖θ̂‖_F + θ_max),   L = ``h_rate_limit`` / dt,

so that the row's whole damping, K_v,i(t) + r(t) (the robust term damps s too), gives that row
alone a rate (K_v,i(t) + r) a_i of at most L wherever K_v can make it so: where r a_i alone passes
L the row keeps K_v = 0 and the robust term. J_h,i(q) is the controller's own signal, ‖θ̂‖ its own
weights, and M₀⁻¹ the nominal inverse inertia at the start, fixed offline with the other gains (no
model is read during the run; along the run M(q) differs from M₀, so the bound is on the nominal
rate). Derived gains take L·dt = 1, the λ·dt at which nnac warns that a loop nears its limit
(:data:`nnac.control.stability.MARGINAL`). The tuning sets λ, the largest eigenvalue of
M₀⁻¹J_eᵀ D J_e with D = K_v + K_θ(‖θ̂₀‖ + θ_max), within λ·dt = 0.5 at the start; a diagonal
entry D_i a_i of D^½ J_e M₀⁻¹ J_eᵀ D^½ is at most that eigenvalue, and so is the largest eigenvalue
of its h rows' block (below), so where the tuning reached its margin no row starts scheduled, and
a run whose h rows stay within L, each alone and together, keeps its K_v bit for bit.

The rows share one limit too. A barrier's curvature is of rank one, φ''(d) Nᵀ∇d ∇dᵀ: it stiffens
every h row along the same joint motion, so rows each within L alone damped that motion together
at up to n − m times L (a scene of random arm 304, :func:`nnac.model.collection.random_arm_urdf`,
with the barrier at κ = 100 and its curvature flat from s/2 on, ``inner = 1``, diverged so). So
the h rows' K_v, as each row alone allows it, is then multiplied by one factor c ∈ [0, 1], the
largest that keeps the h rows' block within the limit,

    λ_max(D_c^½ A_hh D_c^½) ≤ max(L, (1 + s) λ₀),   D_c = c K_v,h + r,   A_hh = J_h M₀⁻¹ J_hᵀ,

with λ₀ = λ_max(r A_hh) the robust term's own rate and s = :data:`FLOOR_SLACK`: where the robust
term alone comes near L or passes it (which K_v cannot undo), the rows' K_v may add at most that
share to its rate, so that a row the stiff motion does not involve keeps its K_v, and c moves
continuously as λ₀ crosses L. λ_max is convex in c, so Newton's method from c = 1, with dλ/dc = λ
Σᵢ K_v,i wᵢ² / D_c,i (w the unit eigenvector), descends onto the largest such c from above, to
within :data:`NEWTON_TOLERANCE` of the bound. The tool rows are the
tuning's and are not in the block: the whole loop's nominal λ is then at most the tool rows' own
plus the block's limit (Weyl's inequality).

Only K_v moves: Λ (so s and the rows' zero, h = 0, the criterion's minimum), the learning gains
and K_θ stay as derived. A K_v ≥ 0 that varies keeps −sᵀK_v s ≤ 0 in the Lyapunov derivative (K_v
is not in the Lyapunov function), the term the paper's argument needs of it.

:func:`scheduled_kv` is the readable reference; :func:`scheduled_kv_into` computes the same,
compiled, for the control loop.
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: Newton's method for the common factor: at most this many steps, and done once λ_max is within
#: this share of its bound (it converges from above, quadratically: at most 7 steps on 6000
#: random blocks).
NEWTON_STEPS = 50
NEWTON_TOLERANCE = 1e-14
#: s [-]: where the robust term alone gives the h rows a rate λ₀ near L or past it, their K_v may
#: raise it to (1 + s) λ₀. A share, not 0: at 0 the largest c would jump to 0 wherever K_v raises
#: λ at all, and would hang on rounding where it hardly does.
FLOOR_SLACK = 0.01


def scheduled_kv(
    kv: np.ndarray,
    jacobian: np.ndarray,
    tool_rows: int,
    mobility: np.ndarray,
    rate_limit: float,
    robust: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The K_v each row takes at this step, and each h row's share of its own.

    Args:
        kv: K_v per task row as derived, tool rows then h rows, (m,) [N·s/m].
        jacobian: J_e, the task's Jacobian at this step (as scaled for the controller), (m, n).
        tool_rows: How many rows of ``kv`` and ``jacobian`` are tool rows (never scheduled).
        mobility: M₀⁻¹, the nominal inverse joint inertia at the start, (n, n).
        rate_limit: L, the largest damping rate the h rows may have, alone and together [1/s].
        robust: r = K_θ(‖θ̂‖_F + θ_max), the robust term's damping at this step [N·s/m].

    Returns:
        K_v for this step, (m,), and K_v,i(t) / K_v,i on the h rows, (m − tool_rows,). Where J has a
        non-finite entry the rows keep their K_v (the control step refuses such a J anyway).
    """
    rows = jacobian[tool_rows:]
    h_kv = kv[tool_rows:]
    block = rows @ mobility @ rows.T  # A_hh = J_h M₀⁻¹ J_hᵀ
    if h_kv.size == 0 or not np.all(np.isfinite(block)):
        return kv.copy(), np.ones_like(h_kv)
    inverse_inertia = np.diag(block)
    over = (h_kv + robust) * inverse_inertia > rate_limit  # then a_i > 0
    allowed = np.clip(rate_limit / np.where(over, inverse_inertia, 1.0) - robust, 0.0, h_kv)
    scheduled = np.where(over, allowed, h_kv)
    scheduled = scheduled * common_factor(scheduled, block, rate_limit, robust)
    return np.concatenate([kv[:tool_rows], scheduled]), scheduled / h_kv


def common_factor(h_kv: np.ndarray, block: np.ndarray, rate_limit: float, robust: float) -> float:
    """The largest c ∈ [0, 1] with λ_max(D^½ A_hh D^½) ≤ max(L, (1 + s) λ₀), D = c K_v,h + r, λ₀
    the same with D = r (s = :data:`FLOOR_SLACK`).

    Args:
        h_kv: The h rows' K_v as each row alone allows it, (k,) [N·s/m].
        block: A_hh = J_h M₀⁻¹ J_hᵀ, (k, k), finite.
        rate_limit: L [1/s].  robust: r [N·s/m].
    """

    def top(c: float) -> tuple[float, np.ndarray, np.ndarray]:
        damping = c * h_kv + robust
        root = np.sqrt(damping)
        values, vectors = np.linalg.eigh(root[:, None] * block * root[None, :])
        return values[-1], vectors[:, -1], damping

    c = 1.0
    rate, vector, damping = top(c)
    if rate <= rate_limit:
        return c
    bound = max(rate_limit, (1.0 + FLOOR_SLACK) * top(0.0)[0])
    if rate <= bound:
        return c
    for _ in range(NEWTON_STEPS):  # λ(0) < bound < λ(c): the slope is positive
        shares = np.divide(h_kv, damping, out=np.zeros_like(damping), where=damping > 0)
        slope = rate * float(np.sum(shares * vector**2))  # dλ/dc
        c = max(0.0, c - (rate - bound) / slope)
        rate, vector, damping = top(c)
        if rate <= bound * (1.0 + NEWTON_TOLERANCE):
            break
    return c


_V, _M = "float64[::1]", "float64[:, ::1]"


@njit(cache=True)
def _common_factor(h_kv, block, rate_limit, robust):
    """:func:`common_factor`, compiled (λ_max and its eigenvector by Jacobi's method)."""
    k = h_kv.size
    damping = np.empty(k)
    vector = np.empty(k)
    c = 1.0
    rate = _top_rate(h_kv, block, robust, c, damping, vector)
    if rate <= rate_limit:
        return c
    floor = _top_rate(h_kv, block, robust, 0.0, np.empty(k), np.empty(k))
    bound = max(rate_limit, (1.0 + FLOOR_SLACK) * floor)
    if rate <= bound:
        return c
    for _ in range(NEWTON_STEPS):
        slope = 0.0
        for i in range(k):
            if damping[i] > 0:
                slope += h_kv[i] / damping[i] * vector[i] ** 2
        c = max(0.0, c - (rate - bound) / (rate * slope))
        rate = _top_rate(h_kv, block, robust, c, damping, vector)
        if rate <= bound * (1.0 + NEWTON_TOLERANCE):
            break
    return c


@njit(cache=True)
def _top_rate(h_kv, block, robust, c, damping, vector):
    """λ_max of D^½ A_hh D^½ with D = c K_v + r; D into ``damping``, the unit eigenvector into
    ``vector``."""
    k = h_kv.size
    matrix = np.empty((k, k))
    for i in range(k):
        damping[i] = c * h_kv[i] + robust
    for i in range(k):
        for j in range(k):
            matrix[i, j] = np.sqrt(damping[i]) * block[i, j] * np.sqrt(damping[j])
    return _largest_eigenpair(matrix, vector)


@njit(cache=True)
def _largest_eigenpair(matrix, vector):
    """The largest eigenvalue of the symmetric ``matrix`` (k, k), overwritten, by cyclic Jacobi
    rotations; its unit eigenvector into ``vector`` (k,)."""
    k = matrix.shape[0]
    rotations = np.eye(k)
    scale = 0.0
    for i in range(k):
        for j in range(k):
            scale += matrix[i, j] ** 2
    for _ in range(100):
        off = 0.0
        for i in range(k):
            for j in range(i + 1, k):
                off += matrix[i, j] ** 2
        if off <= 1e-30 * scale:
            break
        for p in range(k - 1):
            for q in range(p + 1, k):
                if matrix[p, q] == 0.0:
                    continue
                theta = (matrix[q, q] - matrix[p, p]) / (2.0 * matrix[p, q])
                t = np.sign(theta) / (abs(theta) + np.sqrt(theta * theta + 1.0))
                if theta == 0.0:
                    t = 1.0
                cos = 1.0 / np.sqrt(t * t + 1.0)
                sin = t * cos
                for r in range(k):  # columns p and q
                    a, b = matrix[r, p], matrix[r, q]
                    matrix[r, p], matrix[r, q] = cos * a - sin * b, sin * a + cos * b
                for r in range(k):  # rows p and q
                    a, b = matrix[p, r], matrix[q, r]
                    matrix[p, r], matrix[q, r] = cos * a - sin * b, sin * a + cos * b
                for r in range(k):
                    a, b = rotations[r, p], rotations[r, q]
                    rotations[r, p], rotations[r, q] = cos * a - sin * b, sin * a + cos * b
    best = 0
    for i in range(1, k):
        if matrix[i, i] > matrix[best, best]:
            best = i
    for i in range(k):
        vector[i] = rotations[i, best]
    return matrix[best, best]


@njit(f"void({_V}, {_M}, int64, {_M}, float64, float64, {_V}, {_V})", cache=True)
def scheduled_kv_into(kv, jacobian, tool_rows, mobility, rate_limit, robust, out, shares):
    """:func:`scheduled_kv`, compiled: K_v for this step into ``out`` (m,) and the h rows' shares
    into ``shares`` (m − tool_rows,). One signature: another type or layout is a TypeError."""
    m, n = jacobian.shape
    k = m - tool_rows
    for i in range(tool_rows):
        out[i] = kv[i]
    if k <= 0:
        return
    block = np.empty((k, k))
    columns = np.empty(n)
    finite = True
    for i in range(k):
        for j in range(n):
            column = 0.0
            for p in range(n):
                column += mobility[j, p] * jacobian[tool_rows + i, p]
            columns[j] = column
        for r in range(i, k):  # symmetric: each entry once
            entry = 0.0
            for j in range(n):
                entry += jacobian[tool_rows + r, j] * columns[j]
            block[r, i] = block[i, r] = entry
            finite = finite and np.isfinite(entry)
    if not finite:
        for i in range(k):
            out[tool_rows + i] = kv[tool_rows + i]
            shares[i] = 1.0
        return
    scheduled = np.empty(k)
    for i in range(k):
        value = kv[tool_rows + i]
        if (value + robust) * block[i, i] > rate_limit:
            value = min(max(rate_limit / block[i, i] - robust, 0.0), value)
        scheduled[i] = value
    c = _common_factor(scheduled, block, rate_limit, robust)
    for i in range(k):
        out[tool_rows + i] = c * scheduled[i]
        shares[i] = c * scheduled[i] / kv[tool_rows + i]
