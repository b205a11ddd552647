"""A start posture for any serial arm, chosen from its URDF: inside the limits, dexterous, light on the motors.

An arm nobody tuned needs a posture to start from. The middle of every joint's range is a poor default:
it is often stretched out (singular) or pointing straight up. :func:`choose_start_posture`:

1. samples the joint box (each range less :data:`LIMIT_MARGIN` at both ends; at most a turn around
   the value nearest 0) and scores each posture by σ_min(J)/reach — how far it is from a singularity
   of the task rows, free of the arm's size — less a penalty where gravity takes more than
   :data:`GRAVITY_SHARE` of a joint's effort limit;
2. refines the best few by a coordinate search;
3. on a redundant arm, lets those and the best samples fall along their self-motion to a stable rest
   (:func:`nnac.model.self_motion.settle`) and keeps the best-scoring posture that rests: strategy 1 leaves
   the self-motion uncontrolled, and a start where gravity does not pull it keeps it still. Where none
   rests, it keeps the best posture, and the run warns that strategy 1 will let the arm fall.

This is offline work with the nominal model (gravity and effort limits from the URDF), as an engineer
picks a start posture from a datasheet; the controller never sees it. The search is deterministic.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from nnac._stages import staged
from nnac.exceptions import ConfigurationError, EffortLimitError
from nnac.model.reach import reach as reach_of
from nnac.model.self_motion import at_rest, null_basis, null_space_gravity_share, settle

#: Share of each joint's range kept free at both ends of the search box [-].
LIMIT_MARGIN = 0.1
#: Gravity torque, as a share of a joint's effort limit, that a start posture should stay under [-].
GRAVITY_SHARE = 0.5
#: Random postures sampled, and the seed that makes the choice deterministic.
SAMPLES = 256
SEED = 0
#: Best samples refined by the local search, and best samples also let fall to rest unrefined.
REFINED = 6
SETTLED = 64
#: σ_min(J) (relative to the reach) below which no posture of the arm can track the task rows,
#: and below which the chosen one may not be (where gravity forces it there, the arm is too weak).
DEGENERATE = 1e-4
DEXTERITY_FLOOR = 0.05
#: While settling: the share of each range kept free, and the share of the candidate's σ_min(J)
#: that must remain.
SETTLE_MARGIN = 0.02
SETTLE_SIGMA = 0.2
#: Scores within this share of the best one tie [-]: :func:`tie_break` decides between them.
TIE = 1e-6
#: A step of the coordinate search counts only if it raises the score by this share [-]: along a
#: direction the score does not depend on (a joint that moves neither σ_min nor a loaded motor),
#: round-off alone would otherwise walk the posture away.
IMPROVEMENT = 1e-9


@dataclass(frozen=True)
class StartPosture:
    """A start posture and the figures that justify it.

    Attributes:
        q: Joint positions [rad or m], shape (n,).
        sigma_min: Smallest singular value of the task Jacobian at q [m/rad]: 0 at a singularity.
        reach: Radius of the sphere the tool can reach [m] (:func:`nnac.model.reach.reach`).
        limit_margin: Each joint's distance to its nearer limit as a share of its range, (n,);
            NaN for an unbounded joint.
        gravity_share: |g_j(q)| / effort limit of joint j, (n,); 0 where the URDF gives no limit.
        null_space_gravity: The gravity torque along the self-motion, N Nᵀ g(q), as a share of
            the effort limits (:func:`nnac.model.self_motion.null_space_gravity_share`; 0 if n = m).
        at_rest: Whether the self-motion rests at q, stably (:func:`nnac.model.self_motion.at_rest`):
            where it does not, strategy 1 lets the arm fall along it. True if n = m.
        alternatives: Other postures the search found good, best first, each (n,) [rad or m]:
            where a path asked for does not suit q, :mod:`nnac.setup.path_start` tries these.
    """

    q: np.ndarray
    sigma_min: float
    reach: float
    limit_margin: np.ndarray
    gravity_share: np.ndarray
    null_space_gravity: float
    at_rest: bool = True
    alternatives: tuple[np.ndarray, ...] = ()

    @property
    def dexterity(self) -> float:
        """σ_min / reach [1/rad]: a size-free measure of how far from singular the posture is."""
        return self.sigma_min / self.reach if self.reach > 0 else 0.0

    def heaviest_joint(self) -> int:
        """The index of the joint whose effort limit gravity loads most."""
        return int(np.argmax(self.gravity_share))


def search_box(robot, margin_share: float = LIMIT_MARGIN) -> tuple[np.ndarray, np.ndarray]:
    """The box searched [rad or m], (n,) each: each range less ``margin_share`` of it at both ends.

    A joint with no limits, or a range wider than a turn, is searched over one turn around the
    value nearest 0 (a revolute joint repeats itself every 2π, and the networks' inputs stay small).
    """
    lower, upper = robot.lower_limits, robot.upper_limits
    centre = np.clip(0.0, lower, upper)
    low = np.maximum(lower, centre - math.pi)
    high = np.minimum(upper, centre + math.pi)
    margin = margin_share * (high - low)
    return low + margin, high - margin


def score(robot, q: np.ndarray, reach: float) -> float:
    """σ_min(J)/reach less the share of an effort limit that gravity takes beyond
    :data:`GRAVITY_SHARE` [-]: what the search maximises."""
    sigma = np.linalg.svd(robot.jacobian(q), compute_uv=False)[-1] / reach
    load = float(np.max(np.abs(robot.gravity(q)) / robot.effort_limits))
    return sigma - max(0.0, load - GRAVITY_SHARE)


def _refine(robot, q: np.ndarray, value: float, low, high, reach: float):
    """Coordinate search from q: steps of a tenth of the box, halved until no step improves."""
    step = 0.1 * (high - low)
    while step.max() > 1e-3 * max(float((high - low).max()), 1e-9):
        improved = False
        for k in range(q.size):
            for sign in (1.0, -1.0):
                trial = q.copy()
                trial[k] = np.clip(trial[k] + sign * step[k], low[k], high[k])
                trial_value = score(robot, trial, reach)
                if trial_value > value + IMPROVEMENT * max(abs(value), 1e-12):
                    q, value, improved = trial, trial_value, True
        if not improved:
            step = 0.5 * step
    return q, value


def describe_posture(robot, q: np.ndarray) -> StartPosture:
    """The :class:`StartPosture` figures of a given posture q [rad or m], shape (n,)."""

    q = np.asarray(q, dtype=float)
    _, radius = reach_of(robot)
    jacobian = robot.jacobian(q)
    span = robot.upper_limits - robot.lower_limits
    bounded = np.isfinite(span)
    nearer = np.minimum(q - robot.lower_limits, robot.upper_limits - q)
    gravity = robot.gravity(q)
    return StartPosture(
        q=q.copy(),
        sigma_min=float(np.linalg.svd(jacobian, compute_uv=False)[-1]),
        reach=radius,
        limit_margin=np.where(bounded, nearer / np.where(bounded, span, 1.0), np.nan),
        gravity_share=np.abs(gravity) / robot.effort_limits,
        null_space_gravity=(
            null_space_gravity_share(robot, null_basis(jacobian), gravity)
            if robot.n > robot.m
            else 0.0
        ),
        at_rest=at_rest(robot, q),
    )


@staged("start posture search")
def choose_start_posture(robot) -> StartPosture:
    """The start posture for ``robot`` (deterministic): see the module docstring.

    Raises:
        ConfigurationError: if no posture in the box moves the tool along every task axis (the
            task axes do not match the arm's motion: a planar arm given ``xyz``, say).
        EffortLimitError: if the arm holds itself against gravity only where its tool can hardly
            move.
    """

    _, radius = reach_of(robot)
    low, high = search_box(robot)
    generator = np.random.default_rng(SEED)
    samples = [0.5 * (low + high), *generator.uniform(low, high, (SAMPLES, robot.n))]
    values = np.array([score(robot, q, radius) for q in samples])
    order = ranked(values)
    refined = [_refine(robot, samples[i], values[i], low, high, radius) for i in order[:REFINED]]
    best = refined[tie_break(robot, [q for q, _ in refined], [v for _, v in refined])][0]
    sigma = np.linalg.svd(robot.jacobian(best), compute_uv=False)[-1]
    if sigma < DEGENERATE * radius:
        raise ConfigurationError(
            "axes",
            f"{robot.name} cannot move its tool {robot.tool_frame!r} along every task axis "
            f"{robot.axes!r} in any posture tried (largest smallest singular value of J found: "
            f"{sigma:.2g} m/rad); {_axes_hint(robot, best)}",
        )
    if sigma < DEXTERITY_FLOOR * radius:
        _refuse_too_weak(robot, samples, sigma, radius)
    starts = [q for q, _ in refined] + [samples[i] for i in order[:SETTLED]]
    if robot.n > robot.m:
        rested = _best_at_rest(robot, starts, radius)
        best = best if rested is None else rested
    by_score = [refined[i][0] for i in ranked([v for _, v in refined])] + starts[len(refined) :]
    alternatives = tuple(q for q in by_score if not np.array_equal(q, best))
    return replace(describe_posture(robot, best), alternatives=alternatives)


def _refuse_too_weak(robot, samples: list[np.ndarray], sigma: float, radius: float) -> None:
    """Where the arm holds itself only in postures where it cannot move its tool, say which joint
    is too weak (an arm that is merely ill-conditioned everywhere goes on with its best posture)."""
    dexterous = max(samples, key=lambda q: np.linalg.svd(robot.jacobian(q), compute_uv=False)[-1])
    share = np.abs(robot.gravity(dexterous)) / robot.effort_limits
    joint = int(np.argmax(share))
    if share[joint] <= GRAVITY_SHARE:
        return
    raise EffortLimitError(
        f"{robot.name} holds itself against gravity only in postures where its tool can hardly "
        f"move (σ_min(J) = {sigma:.2g} m/rad at best there): where it can, joint "
        f"{robot.joint_names[joint]!r} needs {100 * share[joint]:.0f} % of its effort limit "
        f"({robot.effort_limits[joint]:.3g}); give a stronger joint in the URDF, or a start (--q0)",
        robot.joint_names[joint],
        share[joint] * robot.effort_limits[joint],
        robot.effort_limits[joint],
        GRAVITY_SHARE,
    )


def _best_at_rest(robot, starts: list[np.ndarray], radius: float) -> np.ndarray | None:
    """The best-scoring posture that each start falls to and rests at; None if none rests."""
    low, high = search_box(robot, SETTLE_MARGIN)
    at_rest = []
    for q in starts:
        floor = SETTLE_SIGMA * np.linalg.svd(robot.jacobian(q), compute_uv=False)[-1]
        settled, rested = settle(robot, q, low, high, floor)
        if rested:
            at_rest.append(settled)
    if not at_rest:
        return None
    return at_rest[tie_break(robot, at_rest, [score(robot, q, radius) for q in at_rest])]


def ranked(values) -> np.ndarray:
    """Indices of ``values`` from the highest, where differences below :data:`IMPROVEMENT` of the
    largest do not count (those keep their order): round-off does not reorder near-equal scores."""
    values = np.asarray(values, dtype=float)
    quantum = IMPROVEMENT * max(float(np.max(np.abs(values))), 1e-300)
    return np.lexsort((np.arange(values.size), -np.round(values / quantum)))


def off_centre(robot, q: np.ndarray) -> float:
    """How far q is from the middle of the joint ranges, each joint as a share of its range [-]
    (an unbounded joint counts from 0, per radian)."""
    lower, upper = robot.lower_limits, robot.upper_limits
    bounded = np.isfinite(lower) & np.isfinite(upper)
    # an unbounded joint as the range [−0.5, 0.5]: middle 0, span 1 rad (and no inf − inf)
    lower, upper = np.where(bounded, lower, -0.5), np.where(bounded, upper, 0.5)
    return float(np.linalg.norm((q - 0.5 * (lower + upper)) / (upper - lower)))


def tie_break(robot, candidates: list[np.ndarray], scores) -> int:
    """The index of the best of ``candidates`` (postures (n,) [rad or m]) by ``scores``: the highest
    score; those within :data:`TIE` of it tie, and of them the one nearest the middle of the joint
    ranges (:func:`off_centre`) wins, then the lowest index. So a near-equal score, which round-off
    or a chaotic step (settling along the self-motion) decides, does not choose the posture."""
    scores = np.asarray(scores, dtype=float)
    top = float(np.max(scores))
    tied = np.flatnonzero(scores >= top - TIE * max(abs(top), 1e-300))
    return int(min(tied, key=lambda i: (off_centre(robot, candidates[i]), i)))


def _axes_hint(robot, q: np.ndarray) -> str:
    """Which world axes the tool does move along at q, for the message of a degenerate task."""
    import pinocchio as pin

    full = pin.computeFrameJacobian(
        robot.model, robot.data, q, robot.tool_frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    )[:3]
    u, singular, _ = np.linalg.svd(full)
    rank = int(np.sum(singular > 1e-6 * max(singular[0], 1e-300)))
    if rank == 0:
        return "the tool does not move at all"
    weights = {a: float(np.linalg.norm(u[i, :rank])) for i, a in enumerate("xyz")}
    axes = "".join(sorted(sorted(weights, key=weights.get, reverse=True)[:rank]))
    return f"the tool moves in {rank} dimension(s), best along {axes!r}: try --axes {axes}"
