"""The h rows' K_v, lowered along a run where J_h grows stiffer than the gains were derived for.

Strategy 2's h rows are tuned at the start (:mod:`nnac.setup.tuning`): their K_v is set so that
the loop's fastest damping rate λ is within λ·dt = 0.5 there. J_h does not stay as it was at the
start: a distance barrier's curvature (``clearance``, ``self_collision``) adds φ''(d) Nᵀ∇d ∇dᵀ to
it as a link nears an obstacle, and the limit guard adds its own near a stop. With K_v held, λ·dt climbed past the digital limit of 2 on
arms whose self-motion moves a link fast toward an obstacle, and the run diverged.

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
entry D_i a_i of D^½ J_e M₀⁻¹ J_eᵀ D^½ is at most that eigenvalue, so where the tuning reached its
margin no row starts scheduled, and a run whose h rows stay within L keeps its K_v bit for bit.
Only K_v moves: Λ (so s and the rows' zero, h = 0, the criterion's minimum), the learning gains
and K_θ stay as derived. A K_v ≥ 0 that varies keeps −sᵀK_v s ≤ 0 in the Lyapunov derivative (K_v
is not in the Lyapunov function), the term the paper's argument needs of it.

:func:`scheduled_kv` is the readable reference; :func:`scheduled_kv_into` computes the same,
compiled, for the control loop.
"""

from __future__ import annotations

import numpy as np
from numba import njit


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
        rate_limit: L, the largest damping rate an h row may have alone [1/s].
        robust: r = K_θ(‖θ̂‖_F + θ_max), the robust term's damping at this step [N·s/m].

    Returns:
        K_v for this step, (m,), and K_v,i(t) / K_v,i on the h rows, (m − tool_rows,). A row whose
        a_i is NaN keeps its K_v (the control step refuses a non-finite J anyway).
    """
    rows = jacobian[tool_rows:]
    h_kv = kv[tool_rows:]
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        inverse_inertia = np.einsum("ij,jk,ik->i", rows, mobility, rows)
        over = (h_kv + robust) * inverse_inertia > rate_limit  # NaN compares false: kept
        allowed = np.clip(rate_limit / np.where(over, inverse_inertia, 1.0) - robust, 0.0, h_kv)
    scheduled = np.where(over, allowed, h_kv)
    return np.concatenate([kv[:tool_rows], scheduled]), scheduled / h_kv


_V, _M = "float64[::1]", "float64[:, ::1]"


@njit(f"void({_V}, {_M}, int64, {_M}, float64, float64, {_V}, {_V})", cache=True)
def scheduled_kv_into(kv, jacobian, tool_rows, mobility, rate_limit, robust, out, shares):
    """:func:`scheduled_kv`, compiled: K_v for this step into ``out`` (m,) and the h rows' shares
    into ``shares`` (m − tool_rows,). One signature: another type or layout is a TypeError."""
    m, n = jacobian.shape
    for i in range(tool_rows):
        out[i] = kv[i]
    for i in range(tool_rows, m):
        inverse_inertia = 0.0
        for j in range(n):
            column = 0.0
            for k in range(n):
                column += mobility[j, k] * jacobian[i, k]
            inverse_inertia += jacobian[i, j] * column
        value = kv[i]
        if (kv[i] + robust) * inverse_inertia > rate_limit:  # NaN compares false: kept
            value = min(max(rate_limit / inverse_inertia - robust, 0.0), kv[i])
        out[i] = value
        shares[i - tool_rows] = value / kv[i]
