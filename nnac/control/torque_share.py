"""Strategy 2's redundancy yields its torque where the drives would clip: the h rows' share α.

Under strategy 2 the controller's torque is τ = J_xᵀu_x + J_hᵀu_h = τ_x + τ_h, the tool rows' part
and the h rows' part. The paper has no effort limits. A drive clips each joint on its own, and a
clipped τ is neither τ_x nor τ_x plus a part of τ_h: it bends the tool's torque as much as the
redundancy's. Near an obstacle the barrier's h rows ask for torques the wrist cannot give, and with
τ clipped joint by joint on every step the tool lost its path (a Panda run 290 mm off it) while
the networks, adapting on that error, grew their weights thirtyfold in half a second.

So the tool comes first: where τ is past a limit the controller sends

    τ = τ_x + α τ_h,   α the largest in [0, 1] with τ_lo ≤ τ_x + α τ_h ≤ τ_hi on every joint
                       (then rising back at a bounded rate, below),

and where no α keeps every joint within its limits (τ_x alone is past one, and τ_h cannot bring it
back) α is the largest that keeps within them the joints whose τ_x is: the drives clip the others
as they would have, and the h rows keep acting wherever there is room. (α = 0 there instead cut
the h rows' torque, a joint-limit guard's too, in one step wherever the tool's torque reached a
limit, and sent a random arm's joint into its stop.) Where τ is within the limits, and was over
the last 1 / RELEASE_RATE seconds (below), α = 1 and τ is the paper's τ = J_aᵀu, bit for bit. The
h rows' u is scaled by the same α, so that the logged u still gives τ = J_aᵀu. The adaptation law
reads s, not u, and is unchanged. This is the priority of "saturation in the null space" (Flacco,
De Luca and Khatib) in its simplest form, one factor on the secondary task's torque.

**α falls at once and rises at a bounded rate.** Fitted afresh each step, α flipped between a
small share and 1 from one 1 ms step to the next wherever the h rows' torque hovered at a limit:
each cut let s_h grow, the next step's τ_h fitted again, and τ chattered. On a Panda run beside a
3 cm sphere 2350 of 20 000 steps changed some joint's torque by more than 10 N·m, up to 174 N·m
(libfranka limits a Panda's torque rate to 1000 N·m/s, 1 N·m per step). So α may fall to
whatever fits within one step, as the limits require, but rise by at most
:data:`RELEASE_RATE`·dt per step: the controller passes the cap α_prev + RELEASE_RATE·dt, and
where τ_h must bring a joint back within its limit α is never below the share that does (where no
share fits, as far as the joints with room allow). That run then has 1493 such steps, its largest
117 N·m, and tracks to 6.60 mm against 14.42 (``benchmarks/torque_steps.py``; the jumps left come
mostly from the robust term, docs/mathematics.md). A run that never yields keeps α = 1 and the
paper's τ bit for bit; after a yield τ_h returns to its full share within 1 / RELEASE_RATE
seconds.
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: How fast α may rise [1/s]: from 0 back to 1 in 20 ms at the least. Fast against the h rows'
#: dynamics (the tuning gives them a bandwidth of at most 14 rad/s), so the redundancy gets its
#: torque back long before its task moves; slow against the 1 ms step, so α cannot flip from step
#: to step. On the Panda's five scenes that yield, at 20 and 50 1/s all complete at least 22 mm
#: clear; at 10 1/s one scene's barrier came back too late and its link went into the sphere; at
#: 100 1/s another clipped 1.1 % of its steps and a 3 cm sphere's run tracked to 14.0 mm (6.6 mm
#: at 50).
RELEASE_RATE = 50.0


@njit(cache=True)
def share_h_torque(
    tau: np.ndarray,
    jacobian: np.ndarray,
    u: np.ndarray,
    tool_rows: int,
    lower: np.ndarray,
    upper: np.ndarray,
    cap: float,
) -> float:
    """Fit the h rows' torque inside the effort limits, in place (the module docstring).

    Args:
        tau: τ = J_aᵀu [N·m], (n,): replaced by τ_x + α τ_h.
        jacobian: J_a, the tool rows then the h rows, (m, n).
        u: The controller's u [N], (m,): its h rows scaled by α.
        tool_rows: The tool rows' count t (the first t rows of J_a and u).
        lower, upper: The effort limits [N·m], (n,) each, lower ≤ upper.
        cap: The largest α this step may take [-] (α_prev + RELEASE_RATE·dt; 1 or more: no cap).
            It yields to the limits: where τ_h must bring a joint back within them, α is at
            least the share that does (where no share fits, as far as the joints with room
            allow).

    Returns:
        α [-] in [0, 1]: 1 where τ was within the limits and the cap is at least 1 (τ and u then
        untouched). Else, where some share fits, the cap clipped into the shares that fit (τ then
        within the limits, but for rounding); where none fits, the cap raised to the least share
        that brings back the joints τ_h can bring back, then lowered to the largest that keeps
        the joints whose τ_x is within the limits there.
    """
    n, m = tau.size, u.size
    within = True
    for i in range(n):
        if tau[i] > upper[i] or tau[i] < lower[i]:
            within = False
            break
    if within and cap >= 1.0:
        return 1.0
    low, high = 0.0, 1.0  # the α that keep every joint within its limits: an interval
    headroom = 1.0  # the largest α that keeps within them the joints whose τ_x is
    back = 0.0  # the least α that brings back within them the joints past them τ_h can bring
    tool = np.zeros(n)
    for i in range(n):
        for r in range(tool_rows):
            tool[i] += jacobian[r, i] * u[r]
        rest = tau[i] - tool[i]  # τ_h on joint i
        inside = lower[i] <= tool[i] <= upper[i]
        if rest > 0.0:
            top, bottom = (upper[i] - tool[i]) / rest, (lower[i] - tool[i]) / rest
        elif rest < 0.0:
            top, bottom = (lower[i] - tool[i]) / rest, (upper[i] - tool[i]) / rest
        elif inside:
            continue  # τ_h does not act on this joint, which is within its limits
        else:
            top, bottom = -1.0, 1.0  # no α brings this joint back
        high, low = min(high, top), max(low, bottom)
        if inside:
            headroom = min(headroom, top)
        elif max(bottom, 0.0) <= min(top, 1.0):  # some α in [0, 1] brings this joint back
            back = max(back, bottom)
    fits = high >= low
    # the cap yields to the limits: never below the share that keeps (or brings back) the joints
    alpha = min(high, max(low, cap)) if fits else min(headroom, max(back, cap, 0.0))
    for i in range(n):
        tau[i] = tool[i] + alpha * (tau[i] - tool[i])
        if fits:  # within the limits but for rounding, which the drive would count as a clip
            tau[i] = min(max(tau[i], lower[i]), upper[i])
    for r in range(tool_rows, m):
        u[r] *= alpha
    return alpha
