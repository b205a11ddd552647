"""Small compiled helpers of the loop's hot path: each replaces four or five numpy calls per step.

At the loop's sizes (n ≤ 10) a numpy call costs about a microsecond whatever it computes, so the
per-step clip, stop and health checks are one compiled pass each. The arithmetic is the same as the
numpy it replaces (comparisons and copies only), so results do not change.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def clip_in_place(tau: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> bool:
    """Clip τ into [lower, upper] in place; whether any entry was clipped."""
    clipped = False
    for i in range(tau.size):
        if tau[i] > upper[i]:
            tau[i] = upper[i]
            clipped = True
        elif tau[i] < lower[i]:
            tau[i] = lower[i]
            clipped = True
    return clipped


@njit(cache=True)
def settle_torque(tau: np.ndarray, lower: np.ndarray, upper: np.ndarray, clip: bool) -> int:
    """Check τ finite and, if ``clip``, clip it into [lower, upper] in place: −1 if an entry is not
    finite (τ untouched), else 1 if any entry was clipped, else 0."""
    for i in range(tau.size):
        if not np.isfinite(tau[i]):
            return -1
    if clip and clip_in_place(tau, lower, upper):
        return 1
    return 0


@njit(cache=True)
def stop_in_place(q: np.ndarray, qd: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> bool:
    """Put joints past a limit back at it and remove their velocity into it (an inelastic stop),
    in place; whether any joint was stopped."""
    stopped = False
    for i in range(q.size):
        if q[i] < lower[i]:
            q[i] = lower[i]
            if qd[i] < 0.0:
                qd[i] = 0.0
            stopped = True
        elif q[i] > upper[i]:
            q[i] = upper[i]
            if qd[i] > 0.0:
                qd[i] = 0.0
            stopped = True
    return stopped


@njit(cache=True)
def state_health(q: np.ndarray, qd: np.ndarray, runaway: float) -> int:
    """0 for a finite state within the speed bound, 1 for a non-finite one, 2 for a runaway speed."""
    for i in range(q.size):
        if not (np.isfinite(q[i]) and np.isfinite(qd[i])):
            return 1
    for i in range(qd.size):
        if abs(qd[i]) > runaway:
            return 2
    return 0


_VECTOR, _ROWS = "float64[::1]", "float64[:, ::1]"
_LOG_ROW_SIGNATURE = (
    f"boolean(int64, {_VECTOR}, {_VECTOR}, {_VECTOR}, {_VECTOR}, {_VECTOR}, {_VECTOR}, {_VECTOR}, "
    f"{_ROWS}, {_ROWS}, {_ROWS}, {_ROWS}, {_ROWS}, {_ROWS}, {_ROWS})"
)


def _log_row(k, q, qd, x, xd, tau, task, diagnostics,
             log_q, log_qd, log_x, log_xd, log_tau, log_task, log_diagnostics):  # fmt: skip
    """Row k of the run's log from one step's vectors (x and x_d: their first ``log_x.shape[1]``
    entries, the tool rows), in one call; False (nothing written) if a size does not fit."""
    n, tool = log_q.shape[1], log_x.shape[1]
    if not (
        q.size == n and qd.size == n and tau.size == n and x.size >= tool and xd.size >= tool
        and task.size == log_task.shape[1] and diagnostics.size == log_diagnostics.shape[1]
        and 0 <= k < log_q.shape[0]
    ):  # fmt: skip
        return False
    for i in range(n):
        log_q[k, i], log_qd[k, i], log_tau[k, i] = q[i], qd[i], tau[i]
    for i in range(tool):
        log_x[k, i], log_xd[k, i] = x[i], xd[i]
    for i in range(task.size):
        log_task[k, i] = task[i]
    for i in range(diagnostics.size):
        log_diagnostics[k, i] = diagnostics[i]
    return True


_compiled_log_row = None


def log_row():
    """The compiled log-row writer (see ``_log_row``), typed explicitly so that another argument
    type raises TypeError instead of compiling anew; compiled or loaded from numba's cache on first
    call (a run's log, before its first step), not when nnac is imported."""
    global _compiled_log_row
    if _compiled_log_row is None:
        _compiled_log_row = njit(_LOG_ROW_SIGNATURE, cache=True)(_log_row)
    return _compiled_log_row


@njit(cache=True)
def hessian_rows(flat: np.ndarray, n: int, rows: np.ndarray) -> np.ndarray:
    """Rows of ∂J/∂q_k for every k, (n, len(rows), n), from Pinocchio's kinematic Hessian of a frame
    as its column-major buffer ``flat`` (6·n·n,): entry (i, j, k) of the (6, n, n) tensor,
    ∂J_ij/∂q_k, is flat[i + 6 j + 6 n k]."""
    out = np.empty((n, rows.size, n))
    for k in range(n):
        for r in range(rows.size):
            base = rows[r] + 6 * n * k
            for j in range(n):
                out[k, r, j] = flat[base + 6 * j]
    return out


@njit(cache=True)
def guard_depths(
    q: np.ndarray, middle: np.ndarray, threshold: np.ndarray, depth: np.ndarray, toward: np.ndarray
) -> bool:
    """A limit guard's zones at q: depth[i] = max(0, |qᵢ − middleᵢ| − thresholdᵢ) and toward[i] the
    sign of qᵢ − middleᵢ, written in place; whether any joint is in its zone."""
    inside = False
    for i in range(q.size):
        offset = q[i] - middle[i]
        excess = abs(offset) - threshold[i]
        if excess > 0.0:
            depth[i] = excess
            toward[i] = 1.0 if offset > 0.0 else -1.0
            inside = True
        else:
            depth[i] = 0.0
            toward[i] = 0.0
    return inside
