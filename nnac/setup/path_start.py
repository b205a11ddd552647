"""A start posture chosen for the path asked, where the user gives a path (or a radius) and no q0.

:func:`nnac.model.posture.choose_start_posture` picks an arm's start without knowing the path; a circle of
a given radius, or a given line, may then take a joint past its limit or the arm through a
singularity from there, while another start carries it easily. :func:`choose_start_for_path` tries
the posture search's own candidates (its chosen start first, then the alternatives it ranked),
builds the path at each, moves onto the path's first point where the path is fixed in space, and
follows the whole path with offline inverse kinematics (:func:`nnac.setup.placement.check_path`). Of the
candidates whose path stays inside the limits, away from singularities and within the effort
limits, it keeps the one whose worst point along the path is best: the highest σ_min(J)/reach less
the gravity load beyond :data:`nnac.model.posture.GRAVITY_SHARE`, those that keep
:data:`nnac.setup.placement.LIMIT_CLEARANCE` of every range free first. Ties within
:data:`nnac.model.posture.TIE` go to the posture nearest the middle of the joint ranges, then to the
earlier candidate. Offline work with the nominal model, as an engineer lays out a test; the
controller never sees it. Deterministic.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from weakref import WeakKeyDictionary

import numpy as np

from nnac._stages import staged
from nnac.exceptions import TrajectoryError
from nnac.model.posture import GRAVITY_SHARE, tie_break
from nnac.setup.placement import (
    GRAVITY_LIMIT,
    LIMIT_CLEARANCE,
    RESIDUAL_SHARE,
    PathCheck,
    check_path,
    follow,
)
from nnac.tasks.cartesian import check_reachable
from nnac.trajectories import Trajectory

#: Candidate postures tried, at most (the posture search ranks about 70).
CANDIDATES = 32
#: The search stops once this many candidates carry the path clear of the limits
#: (:data:`LIMIT_CLEARANCE`), and keeps the best of them.
ENOUGH = 4
#: Times at which a path is checked against the arm's reach.
REACH_SAMPLES = 1001
#: Newton iterations that move a candidate onto the first point of a path fixed in space.
ONTO_PATH = 60


@dataclass(frozen=True)
class PathStart:
    """A start posture chosen for a path, with the path built there and what following it found.

    Attributes:
        q: The start posture [rad or m], shape (n,).
        trajectory: The desired path, built at q.
        check: What offline inverse kinematics met along it (:class:`nnac.setup.placement.PathCheck`).
        tried: How many candidate postures were tried (the search stops at :data:`ENOUGH` that
            carry the path clear of the limits).
        index: Which candidate it is (0: the start the arm has without a path).
    """

    q: np.ndarray
    trajectory: Trajectory
    check: PathCheck
    tried: int
    index: int


@dataclass(frozen=True)
class _Miss:
    """Why one candidate does not carry the path, and how far it is from doing so (lower: closer)."""

    reason: str
    distance: float


def path_score(check: PathCheck, reach: float) -> float:
    """The worst point of a path [-]: σ_min(J)/reach along it less the gravity load beyond
    :data:`nnac.model.posture.GRAVITY_SHARE` of an effort limit (what the posture search maximises at one
    posture, here at the path's worst)."""
    return check.sigma_min / reach - max(0.0, check.gravity_share - GRAVITY_SHARE)


@staged("search for a start posture that carries the path")
def choose_start_for_path(
    robot, build: Callable[[np.ndarray], Trajectory], duration: float
) -> PathStart:
    """The start posture that carries the path ``build(q)`` best (see the module docstring).

    Args:
        robot: The arm (:class:`nnac.model.robot.Robot`), its own start already chosen or given.
        build: The desired path for a start posture q [rad or m], (n,); it may raise
            :class:`~nnac.exceptions.TrajectoryError` where no such path suits q.
        duration: How long the run follows the path [s].

    Raises:
        TrajectoryError: where no candidate carries the path, naming the closest one's problem.
    """
    report = robot.start_report()
    starts = [robot.start_posture, *report.alternatives][:CANDIDATES]
    found, misses, tried = [], [], 0
    for index, start in enumerate(starts):
        tried = index + 1
        try:
            trajectory = build(start)
            _within_reach(robot, trajectory, duration)
            q = _onto_path(robot, start, trajectory, report.reach)
            check = check_path(robot, q, trajectory, duration)
        except _UnfitError as error:
            misses.append(error.miss)
            continue
        except TrajectoryError as error:  # no such path suits this start (a wrong entry raises)
            misses.append(_Miss(str(error), np.inf))
            continue
        miss = _problem(check, report.reach)
        if miss is not None:
            misses.append(miss)
            continue
        found.append((index, q, trajectory, check))
        if sum(entry[3].limit_margin >= LIMIT_CLEARANCE for entry in found) >= ENOUGH:
            break
    if not found:
        closest = min(misses, key=lambda miss: miss.distance)
        raise TrajectoryError(
            f"none of the {len(starts)} start postures tried carries the path on {robot.name}; "
            f"the closest: {closest.reason}"
        )
    index, q, trajectory, check = _best(robot, found, report.reach)
    return PathStart(q, trajectory, check, tried, index)


class _UnfitError(Exception):
    """A candidate that cannot even start the path (internal: becomes a :class:`_Miss`)."""

    def __init__(self, miss: _Miss):
        super().__init__(miss.reason)
        self.miss = miss


def _within_reach(robot, trajectory: Trajectory, duration: float) -> None:
    """Refuse a path that leaves the arm's reach anywhere (no start posture changes that)."""
    times = np.linspace(0.0, duration, REACH_SAMPLES)
    try:
        check_reachable(robot, trajectory.sample(times).position, times)
    except TrajectoryError as error:
        raise _UnfitError(_Miss(str(error), 3.0)) from None


def _onto_path(robot, q: np.ndarray, trajectory: Trajectory, reach: float) -> np.ndarray:
    """q itself where the path starts at its tool, else q moved onto the path's first point
    (damped least squares, the self-motion pulled back toward q), inside the joint limits."""
    target = robot.task_samples(trajectory.sample(np.zeros(1))).position[0]
    if np.linalg.norm(robot.task_difference(target, robot.position(q))) <= 1e-9 * reach:
        return q
    path, misses, _ = follow(robot, q, target[None], iterations=ONTO_PATH)
    if misses[0] > RESIDUAL_SHARE * reach:
        raise _UnfitError(_Miss(f"the path's start is out of reach (missed by {misses[0]:.3g} m)",
                           misses[0] / reach))  # fmt: skip
    moved = path[0]
    outside = np.maximum(robot.lower_limits - moved, moved - robot.upper_limits)
    if np.any(outside > 0):
        joint = int(np.argmax(outside))
        raise _UnfitError(_Miss(f"reaching the path's start takes joint {robot.joint_names[joint]!r} "
                           f"{outside[joint]:.3g} past its limit", 1.0 + outside[joint]))  # fmt: skip
    return moved


def _problem(check: PathCheck, reach: float) -> _Miss | None:
    """Why a path check disqualifies its candidate (with how far it is from passing), or None."""
    problem = check.problem(reach)
    if problem is not None:
        if check.residual > RESIDUAL_SHARE * reach:
            return _Miss(problem, 2.0 + check.residual / reach)
        if check.limit_margin < 0:
            return _Miss(f"{problem} (by {-100 * check.limit_margin:.1f} % of its range)",
                         -check.limit_margin)  # fmt: skip
        return _Miss(problem, 1.0 - check.sigma_min / max(check.sigma_start, 1e-300))
    if check.gravity_share > GRAVITY_LIMIT:
        return _Miss(
            f"along it joint {check.gravity_joint!r} needs {100 * check.gravity_share:.0f} % of "
            f"its effort limit against gravity (over {100 * GRAVITY_LIMIT:.0f} %)",
            check.gravity_share - GRAVITY_LIMIT,
        )
    return None


def _best(robot, found: list, reach: float) -> tuple:
    """The best candidate: clear of the limits first, then by :func:`path_score`, ties to
    :func:`nnac.model.posture.tie_break`'s rule (nearest the middle of the ranges, then the earliest)."""
    clear = [entry for entry in found if entry[3].limit_margin >= LIMIT_CLEARANCE]
    pool = clear or found
    scores = [path_score(check, reach) for _, _, _, check in pool]
    return pool[tie_break(robot, [q for _, q, _, _ in pool], scores)]


_CHOSEN: WeakKeyDictionary = WeakKeyDictionary()


def cached_start_for_path(robot, key: str, search: Callable[[], PathStart | None]):
    """``search()`` once per arm and ``key`` (the path asked, as text), kept while the arm lives:
    a run prepares its start posture and its path from the same choice."""
    chosen = _CHOSEN.setdefault(robot, {})
    if key not in chosen:
        chosen[key] = search()
    return chosen[key]
