"""The h rows' K_v, lowered along a run where J_h grows stiffer than the gains were derived for.

Strategy 2's h rows are tuned at the start (:mod:`nnac.setup.tuning`): their K_v is set so that
the loop's fastest damping rate λ, the largest eigenvalue of M⁻¹ J_eᵀ K_v J_e, is within
λ·dt = 0.5 there. J_h does not stay as it was at the start: a distance barrier's curvature
(``clearance``, ``self_collision``) adds φ''(d) Nᵀ∇d ∇dᵀ to it as a link nears an obstacle, and the
limit guard adds its own near a stop. With K_v held, λ·dt climbed past the digital limit of 2 on
arms whose self-motion moves a link fast toward an obstacle, and the run diverged.

So each h row i is given, at every step,

    K_v,i(t) = min(K_v,i, L / (J_h,i(q) M₀⁻¹ J_h,iᵀ(q))),   L = ``h_rate_limit`` / dt,

the K_v under which that row alone damps at most at the rate L. J_h,i(q) is the controller's own
signal, and M₀⁻¹ the nominal inverse inertia at the start, fixed offline with the other gains (no
model is read during the run). Derived gains take L·dt = 1, the λ·dt at which nnac warns that a
loop nears its limit (:data:`nnac.control.stability.MARGINAL`), twice what they are derived for
at the start. A diagonal entry of K_v^½ J_e M₀⁻¹ J_eᵀ K_v^½ is at most its largest eigenvalue, so
a row never starts scheduled, and a run whose h rows stay within L keeps its K_v bit for bit.
Only K_v moves: Λ (so s and the rows' zero, h = 0, the criterion's minimum), the
learning gains and the robust term stay as derived. A positive K_v that varies keeps −sᵀK_v s ≤ 0
in the Lyapunov derivative, the term the paper's argument needs of it.

:func:`scheduled_kv` is the readable reference; :func:`scheduled_kv_into` computes the same,
compiled, for the control loop.
"""

from __future__ import annotations

import numpy as np
from numba import njit


def scheduled_kv(
    kv: np.ndarray, jacobian: np.ndarray, tool_rows: int, mobility: np.ndarray, rate_limit: float
) -> tuple[np.ndarray, np.ndarray]:
    """The K_v each row takes at this step, and each h row's share of its own.

    Args:
        kv: K_v per task row as derived, tool rows then h rows, (m,) [N·s/m].
        jacobian: J_e, the task's Jacobian at this step (as scaled for the controller), (m, n).
        tool_rows: How many rows of ``kv`` and ``jacobian`` are tool rows (never scheduled).
        mobility: M₀⁻¹, the nominal inverse joint inertia at the start, (n, n).
        rate_limit: L, the largest damping rate an h row may have alone [1/s].

    Returns:
        K_v for this step, (m,), and K_v,i(t) / K_v,i on the h rows, (m − tool_rows,). A row whose
        J_h,i is not finite keeps its K_v (the control step refuses such a signal).
    """
    rows = jacobian[tool_rows:]
    with np.errstate(invalid="ignore", over="ignore"):
        rates = kv[tool_rows:] * np.einsum("ij,jk,ik->i", rows, mobility, rows)
        shares = np.where(rates > rate_limit, rate_limit / np.where(rates > 0, rates, 1.0), 1.0)
    return np.concatenate([kv[:tool_rows], kv[tool_rows:] * shares]), shares


@njit(cache=True)
def scheduled_kv_into(kv, jacobian, tool_rows, mobility, rate_limit, out, shares):
    """:func:`scheduled_kv`, compiled: K_v for this step into ``out`` (m,) and the h rows' shares
    into ``shares`` (m − tool_rows,)."""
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
        rate = kv[i] * inverse_inertia
        share = rate_limit / rate if rate > rate_limit else 1.0  # NaN compares false: kept
        shares[i - tool_rows] = share
        out[i] = kv[i] * share
