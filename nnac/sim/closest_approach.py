"""Where a run with obstacles came nearest to one, and why it came that near: a diagnostic of the
logged q against the ground-truth geometry, after the run (the controller never sees it).

At the logged posture of least clearance (:func:`nnac.model.collision.clearances`) it finds the
nearest link and obstacle, how fast the self-motion can move that link away (the leverage
‖Nᵀ∇d‖ [m/rad], N an orthonormal basis of the null space of the tool's J, d the pair's signed
distance) and, for a criterion with a ``clearance`` term, the barrier's push along the
self-motion against the other terms' pull back along it (‖Nᵀ∇Ω_clearance‖ and the share of
Nᵀ∇Ω_others opposing it, [1/rad] in Ω's units). At equilibrium the two meet (h = 0): a link the
self-motion barely moves needs a barrier that pushes hard, so a lighter rest posture beside the
barrier, not a stiffer loop, is the lever (docs/strategies.md).

A run that went into an obstacle (clearance < 0) is ``degraded``: the plant does not model
contact, so what followed is not a motion the arm could make.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nnac.checks import SHOWN_CHARS, one_line
from nnac.model.collision import CollisionModel, clearances
from nnac.model.distance_derivatives import pair_derivatives
from nnac.model.self_motion import null_basis
from nnac.tasks.criteria import Clearance, LimitGuard, RestPosture, WeightedSum
from nnac.tasks.criteria.distance_barrier import SAFETY

#: A run whose clearance falls below this share of the barrier's safety distance gets a note on
#: why (2 cm at the default 0.1 m, pink's d_min).
SHORT_SHARE = 0.2
#: A joint this near a position limit [rad] at the closest approach counts as held there.
AT_LIMIT = 1e-3
#: Below this leverage [m/rad] the self-motion does not move the link at all there.
NO_LEVERAGE = 1e-3
#: The other terms' pull, as a share of the barrier's push, below which the two had not met (the
#: self-motion still catching up with the path, h not at rest).
MET_SHARE = 0.5
#: The levers the note names (a scenario file's ``[strategy]`` line; the command line's ``+``
#: gives every term weight 1): the rest posture lightened beside the barrier by this factor, its
#: weight over the barrier's from 1 to 0.2 as measured in docs/strategies.md (from the weights the
#: run had, :func:`lighter_rest`), or, without a rest posture, the barrier weighed more.
LIGHTEN = 5.0
HEAVIER_BARRIER = (
    'in a scenario file, the clearance term\'s weight, { name = "clearance", weight = 5 }'
)


@dataclass(frozen=True)
class ClosestApproach:
    """The run's closest approach to an obstacle.

    Attributes:
        t: Its time [s].  row: its log row.
        clearance: The least signed distance there [m] (< 0 inside the obstacle), between the
            criterion's shapes (:mod:`nnac.model.collision`: meshes as their convex hulls).
        link: The nearest link's name.  obstacle: the obstacle's name.
        leverage: ‖Nᵀ∇d‖ [m/rad]: how fast the self-motion moves the link away.
        push: ‖Nᵀ∇Ω‖ of the criterion's ``clearance`` terms (weights included); None where the
            acting criterion has none (strategy 1, or a criterion that does not see obstacles)
            or its gradient failed there.
        pull: The other terms' Nᵀ∇Ω component against the push (≥ 0); None with ``push``.
        at_limit: The joints held at a position limit there, by name.
        safety: The barrier's safety distance s [m] (its default where no barrier acts).
        strategy2: Whether the run's task acted on a criterion (strategy 2).
        redundancy: n − m, the self-motion's dimension for the task (0: the arm has none).
        rest: The criterion's ``rest_posture`` terms' weight over its ``clearance`` terms' [-]
            (the lever the note names lightens it), None without a ``rest_posture`` term.
        others: Whether the criterion has terms besides rest postures and clearances (a
            manipulability, a user's): the lever then names the weights, not a criterion line
            that would drop those terms.
        failure: Why the criterion's gradient could not be read there (a user's criterion that
            raised or gave a non-finite value), else None.
    """

    t: float
    row: int
    clearance: float
    link: str
    obstacle: str
    leverage: float
    push: float | None
    pull: float | None
    at_limit: tuple[str, ...]
    safety: float
    strategy2: bool
    redundancy: int
    rest: float | None = 1.0
    failure: str | None = None
    others: bool = False

    @property
    def short(self) -> bool:
        """Whether the clearance fell below :data:`SHORT_SHARE` of the safety distance."""
        return self.clearance < SHORT_SHARE * self.safety

    def note(self) -> str | None:
        """One line on why the run came this near, and the lever; None where it kept clear."""
        if not self.short:
            return None
        depth = f"{abs(self.clearance) * 1e3:.1f} mm"
        near = f"went {depth} into" if self.clearance < 0 else f"came within {depth} of"
        where = f"{self.link!r} {near} {self.obstacle!r} at t = {self.t:.2f} s"
        if self.row == 0:
            return f"{where}, at the start: a start posture (--q0) or an obstacle farther off"
        if not self.redundancy:
            return (f"{where}: the arm has no self-motion for this task (n = m), so no criterion "
                    "can move it away; a path or a start farther off can")  # fmt: skip
        if not self.strategy2:
            return (f"{where}: strategy 1 (τ = Jᵀu) acts on no criterion; strategy 2 is the one "
                    "that can keep clear (--strategy augmented --criterion "
                    "rest_posture+clearance)")  # fmt: skip
        if self.failure is not None:
            return f"{where}; the criterion's gradient could not be read there: {self.failure}"
        if self.push is None:
            return (f"{where}: the criterion does not see the obstacles; add a clearance term "
                    "to it (--criterion rest_posture+clearance)")  # fmt: skip
        return f"{where}: {self._balance()}"

    def _balance(self) -> str:
        """The note's reading of the leverage and of the push against the pull, with the lever."""
        lever = HEAVIER_BARRIER if self.rest is None else lighter_rest(self.rest, self.others)
        limits = (f"; held at a limit there: {', '.join(map(repr, self.at_limit))}"
                  if self.at_limit else "")  # fmt: skip
        moves = f"|Nᵀ∇d| = {self.leverage:.3g} m/rad"
        if self.leverage < NO_LEVERAGE:
            return (
                f"the self-motion does not move it away there ({moves}): the path puts the "
                f"link there from this posture{limits}; a lighter posture term lets the "
                f"self-motion leave the posture before ({lever}), or a path farther off"
            )
        if self.pull < MET_SHARE * self.push:
            return (
                f"the self-motion moves it away at {moves} there, and the barrier pushed "
                f"({self.push:.3g}) with the other terms pulling back only {self.pull:.3g}: "
                f"the self-motion had not caught up with the path{limits}"
            )
        return (
            f"the self-motion moves it away at {moves} there, and the barrier's push along it "
            f"({self.push:.3g}) met the other terms' pull back ({self.pull:.3g}){limits}; "
            f"weighing the other terms less lets the barrier push farther ({lever})"
        )

    def to_dict(self, explain: bool = True) -> dict:
        """JSON-friendly figures for ``log.json``, with the :meth:`note` where ``explain`` (a
        complete or degraded run: the note reads an arm that followed its path)."""
        return {
            "t_s": self.t, "clearance_m": self.clearance, "link": self.link,
            "obstacle": self.obstacle, "leverage_m_per_rad": self.leverage,
            "barrier_push": self.push, "other_pull": self.pull,
            "joints_at_limit": list(self.at_limit),
            "note": self.note() if explain else None,
        }  # fmt: skip


def lighter_rest(share: float, others: bool = False) -> str:
    """The lever for a rest posture that weighs ``share`` [-] of the criterion's clearance terms:
    that share divided by :data:`LIGHTEN`, as a scenario file's criterion line, or, where the
    criterion has ``others`` terms the line would drop, as the weights alone."""
    lighter = f"{share / LIGHTEN:.3g}"
    if others:
        return (f"the rest posture's weight at {lighter} of the clearance terms' (it is "
                f"{share:.3g}), the other terms kept")  # fmt: skip
    return (
        f'in a scenario file, criterion = [{{ name = "rest_posture", weight = {lighter} }}, '
        '"clearance"]'
    )


def criterion_terms(criterion) -> list[tuple[float, object]]:
    """The leaves of a criterion with their weights in it, through limit guards and (nested)
    weighted sums (the guard's own term is not a leaf); empty for None."""
    if criterion is None:
        return []
    if isinstance(criterion, LimitGuard):
        return criterion_terms(criterion.base)
    if isinstance(criterion, WeightedSum):
        return [(weight * inner, term) for weight, part in zip(criterion.term_weights,
                criterion.terms) for inner, term in criterion_terms(part)]  # fmt: skip
    return [(1.0, criterion)]


def barrier_terms(criterion) -> list[tuple[float, Clearance]]:
    """The ``clearance`` terms of a criterion with their weights in it (:func:`criterion_terms`)."""
    return [(w, term) for w, term in criterion_terms(criterion) if isinstance(term, Clearance)]


def closest_approach(robot, obstacles, q: np.ndarray, clearance: np.ndarray, t: np.ndarray,
                     criterion=None, model: CollisionModel | None = None) -> ClosestApproach:  # fmt: skip
    """The closest approach of a run.

    Args:
        robot: The arm (:class:`~nnac.model.robot.Robot`).
        obstacles: The run's :class:`~nnac.model.obstacles.Obstacle` tuple, at least one.
        q: The logged postures [rad], (N, n).  clearance: the logged clearance [m], (N,).
        t: The logged times [s], (N,).
        criterion: The criterion the task acted on (strategy 2's), or None (strategy 1).
        model: The :class:`~nnac.model.collision.CollisionModel` of ``robot`` and ``obstacles``
            where the caller has one, else built here.
    """
    row = int(np.argmin(clearance))
    posture = np.asarray(q[row], dtype=float)
    model = CollisionModel(robot, tuple(obstacles)) if model is None else model
    collision, kinematics = model.data(), robot.task_kinematics
    arm = kinematics.arm_state(posture, kinematics.model.createData())
    contact = model.nearest(arm.data, collision, model.obstacle_pairs)
    model.place(arm.data, collision)
    _, gradient, _ = pair_derivatives(arm, model, collision, contact.pair)
    basis = null_basis(robot.jacobian(posture))
    terms = barrier_terms(criterion)
    push, pull, failure = _push_and_pull(criterion, terms, arm, basis)
    first, second = contact.shapes
    return ClosestApproach(
        t=float(t[row]), row=row, clearance=float(clearance[row]),
        link=model.link_names[first], obstacle=model.link_names[second],
        leverage=float(np.linalg.norm(basis.T @ gradient)), push=push, pull=pull,
        at_limit=_held(robot, posture),
        safety=min((term.safety for _, term in terms), default=SAFETY),
        strategy2=criterion is not None, redundancy=int(basis.shape[1]),
        rest=_rest_share(criterion, terms), failure=failure,
        others=any(not isinstance(term, (RestPosture, Clearance))
                   for _, term in criterion_terms(criterion)),
    )  # fmt: skip


def _rest_share(criterion, terms) -> float | None:
    """The rest posture terms' weight over the clearance terms' (1 without a clearance term),
    None without a rest posture term."""
    rest = [w for w, term in criterion_terms(criterion) if isinstance(term, RestPosture)]
    if not rest:
        return None
    return sum(rest) / (sum(w for w, _ in terms) or 1.0)


def _push_and_pull(criterion, terms, arm, basis: np.ndarray):
    """The barrier's ‖Nᵀ∇Ω‖ and the other terms' component against it, or (None, None) without a
    barrier term; and why the gradient could not be read (a user's code may raise here, after
    the run: the diagnostic must not replace the run's outcome), else None."""
    if not terms:
        return None, None, None
    try:
        barrier = basis.T @ sum(weight * term.gradient_at(arm) for weight, term in terms)
        others = basis.T @ np.asarray(criterion.gradient_at(arm), dtype=float) - barrier
    except Exception as error:  # any error of a user's criterion
        text = one_line(" ".join(str(error).split()), SHOWN_CHARS)
        return None, None, f"{type(error).__name__}: {text}" if text else type(error).__name__
    if not (np.all(np.isfinite(barrier)) and np.all(np.isfinite(others))):
        return None, None, "its gradient is not finite there"
    push = float(np.linalg.norm(barrier))
    pull = max(0.0, -float(others @ barrier) / push) if push > 0 else 0.0
    return push, pull, None


def _held(robot, q: np.ndarray) -> tuple[str, ...]:
    """The joints within :data:`AT_LIMIT` of a position limit at q (or past it), by name."""
    near = np.minimum(q - robot.lower_limits, robot.upper_limits - q) < AT_LIMIT
    return tuple(name for name, held in zip(robot.joint_names, near) if held)


def contact_reason(approach: ClosestApproach) -> str | None:
    """The verdict's phrase for a run that went into an obstacle; None where it did not."""
    if approach.clearance >= 0.0:
        return None
    return (
        f"{approach.link!r} went {-approach.clearance * 1e3:.1f} mm into {approach.obstacle!r} "
        f"at t = {approach.t:.2f} s (the plant does not model contact)"
    )


def attach_clearance(log, robot, obstacles, criterion=None) -> None:
    """Give the run's log its clearance and closest approach, and its verdict for contact.

    ``log.clearance`` [m], (N,), is the arm's clearance from ``obstacles`` at each logged q
    (:func:`nnac.model.collision.clearances`); ``log.metadata["closest_approach"]`` is
    :meth:`ClosestApproach.to_dict`, its note only for a complete or degraded run; a complete
    or degraded run that went into an obstacle is ``degraded`` with the reason, while a diverged
    or interrupted one keeps its status. Nothing without obstacles or where no shape of the arm
    can move near them, or where a logged q is not finite.

    Args:
        log: The run's :class:`~nnac.sim.log.SimulationLog` (q (N, n) [rad], t (N,) [s]).
        robot: The arm (:class:`~nnac.model.robot.Robot`).
        obstacles: The run's :class:`~nnac.model.obstacles.Obstacle` tuple (may be empty).
        criterion: The criterion the task acted on (strategy 2's), or None (strategy 1).
    """
    if not obstacles:
        return
    model = CollisionModel(robot, tuple(obstacles))  # one for both: building it hulls the meshes
    values = clearances(robot, obstacles, log.q, model)
    if not np.all(np.isfinite(values)):
        return
    log.clearance = values
    approach = closest_approach(robot, obstacles, log.q, values, log.t, criterion, model)
    settled = log.status in ("complete", "degraded")
    reason = contact_reason(approach)
    if reason is not None and settled:
        log.status = "degraded"
        log.metadata["verdict"] = [*log.metadata.get("verdict", ()), reason]
    log.metadata["closest_approach"] = approach.to_dict(explain=settled)
