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
