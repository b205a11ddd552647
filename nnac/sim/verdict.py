"""Whether a run that went to the end went well: ``complete`` only when it was healthy.

A run that reached its end is ``degraded`` (with its reasons, in ``log.json`` and on the terminal;
``nnac run`` then exits with status 3) when, over its settled part (the last 5 s, or the last half
of a shorter run):

* the tool's RMS error exceeds :data:`TRACKING_SHARE` of the arm's reach (tracking lost),
* more than :data:`CLIPPED_SHARE` of all steps had their torque clipped to the effort limits,
* more than :data:`STOPPED_SHARE` of all steps had a joint held at a position limit by the plant,
* the weights grew past :data:`THETA_GROWTH` times their start (‖θ̂‖, for a controller that logs it).
"""

from __future__ import annotations

import numpy as np

#: Tracking counts as lost above this share of the arm's reach (RMS over the settled part).
TRACKING_SHARE = 0.1
#: More clipped steps than this share of the run degrade it.
CLIPPED_SHARE = 0.01
#: More steps with a joint against a position limit than this share degrade it.
STOPPED_SHARE = 0.01
#: ‖θ̂‖ at the end above this many times max(‖θ̂‖ at the start, 1) degrades the run.
THETA_GROWTH = 100.0
#: The settled part of a run: its last SETTLED seconds, or its last half if shorter.
SETTLED = 5.0


def settled_window(duration: float) -> float:
    """The length [s] of the part of a ``duration``-second run the verdict judges."""
    return min(SETTLED, 0.5 * duration)


def degradations(log, reach: float, robot=None, self_motion_free: bool = False) -> list[str]:
    """Why the run of ``log`` (on an arm of ``reach`` [m]) is degraded: one phrase per reason.

    Args:
        log: The run's :class:`~nnac.sim.log.SimulationLog`.
        reach: The arm's reach [m].
        robot: The run's :class:`~nnac.model.robot.Robot`; with it, a run held at its position limits
            names the joints and the limits.
        self_motion_free: Whether the task left a self-motion uncontrolled (strategy 1 on a
            redundant arm): then the reason says that strategy 2 controls it.
    """
    reasons = []
    steps = max(log.t.size, 1)
    window = settled_window(log.duration)
    if log.t.size > 1:
        rms = log.rms_error(window)
        if not rms <= TRACKING_SHARE * reach:
            reasons.append(
                f"tracking lost: RMS error {rms * 1e3:.1f} mm over the last {window:g} s, above "
                f"{TRACKING_SHARE:.0%} of the arm's reach ({TRACKING_SHARE * reach * 1e3:.0f} mm)"
            )
    clipped = int(np.count_nonzero(log.saturated))
    if clipped > CLIPPED_SHARE * steps:
        reasons.append(
            f"{clipped / steps:.1%} of the steps clipped to the effort limits (over "
            f"{CLIPPED_SHARE:.0%})"
        )
    stopped = log.stopped
    if stopped is not None and np.count_nonzero(stopped) > STOPPED_SHARE * steps:
        reason = (
            f"{np.count_nonzero(stopped) / steps:.1%} of the steps with a joint held at a position "
            f"limit (over {STOPPED_SHARE:.0%})"
        )
        if robot is not None:
            reason += ": " + ", ".join(joints_at_limits(log.q, robot))
        if self_motion_free:
            reason += (
                "; strategy 1 leaves the self-motion to gravity and inertia (τ = Jᵀu), "
                'strategy 2 ("augmented") controls it'
            )
        reasons.append(reason)
    theta = log.theta_norm
    if theta is not None and theta.size:
        start = max(float(theta[0]), 1.0)
        if not float(theta[-1]) <= THETA_GROWTH * start:
            reasons.append(
                f"the weights grew from ‖θ̂‖ = {theta[0]:.3g} to {theta[-1]:.3g} (over "
                f"{THETA_GROWTH:g} times)"
            )
    return reasons


def joints_at_limits(q: np.ndarray, robot, most: int = 3) -> list[str]:
    """The joints that spent most steps at a position limit, up to ``most``, as phrases such as
    "'joint2' at its upper limit 1.763 rad in 96.9% of the steps" (q: (N, n) [rad]). At or past
    it: the Pinocchio plant's stops hold a joint exactly there, MuJoCo's soft limits a little past."""
    steps = max(q.shape[0], 1)
    found = []
    for side, limits in (("lower", robot.lower_limits), ("upper", robot.upper_limits)):
        finite = np.isfinite(limits)
        past = q - limits if side == "upper" else limits - q
        at = (past >= -1e-9) & finite
        for joint in np.flatnonzero(at.any(axis=0)):
            found.append((int(at[:, joint].sum()), side, int(joint), float(limits[joint])))
    found.sort(reverse=True)
    return [
        f"'{robot.joint_names[joint]}' at its {side} limit {limit:.4g} rad in "
        f"{count / steps:.1%} of the steps"
        for count, side, joint, limit in found[:most]
    ]
