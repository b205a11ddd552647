"""The default path for any arm, placed and sized from its start posture, and the check of any path.

:func:`check_path` follows a desired path with offline inverse kinematics from the start posture
(damped least squares; a redundant arm's self-motion pulled back toward the start) and reports what a
run along it would meet: the smallest σ_min(J), the reach margin, the closest approach to a joint limit
and the largest gravity load on a motor. It refuses a path the arm cannot follow at all.

:func:`place_circle` sizes the default circle to the arm (a tenth of its reach, at most 0.1 m) and
chooses its plane among the task axes' planes, vertical planes first, by the smallest σ_min(J) along
it (planes that keep :data:`LIMIT_CLEARANCE` of every joint's range free first); if no plane
passes, it halves the radius. This is offline work with the nominal kinematics (and
gravity), as an engineer lays out a test path; the controller never sees it.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import permutations

import numpy as np
import pinocchio as pin

from nnac._stages import staged
from nnac.exceptions import TrajectoryError
from nnac.model.reach import reach
from nnac.trajectories import (
    Circle,
    ConstantOrientation,
    MinimumJerkLine,
    PoseTrajectory,
    Trajectory,
)

#: The default circle's radius as a share of the arm's reach, and its largest radius [m].
RADIUS_SHARE = 0.1
MAX_RADIUS = 0.1
#: Period of the default circle [s] (the paper's).
PERIOD = 5.0
#: Travel time of the default line of a one-axis task [s].
LINE_DURATION = 2.0
#: Halvings of the default radius tried before giving up.
HALVINGS = 3
#: Samples of the path the offline inverse kinematics visits.
SAMPLES = 72
#: A path point the inverse kinematics misses by more than this share of the reach is unreachable.
RESIDUAL_SHARE = 1e-4
#: σ_min(J) along the path may fall to this share of its value at the start, no lower.
CONDITIONING_SHARE = 0.5
#: Largest gravity torque along the path, as a share of an effort limit, the check lets through.
GRAVITY_LIMIT = 0.9
#: Share of each joint's range a path should keep free along its way [-]: the offline inverse
#: kinematics holds the self-motion back toward the start, the closed loop does not quite, and a
#: path that passes a limit closer than this takes joints onto their stops in a run.
LIMIT_CLEARANCE = 0.05


@dataclass(frozen=True)
class PathCheck:
    """What a run along a path would meet, from offline inverse kinematics.

    Attributes:
        sigma_min: Smallest σ_min(J) along the path [m/rad].
        sigma_start: σ_min(J) at the start posture [m/rad].
        reach_margin: Reach radius less the farthest path point's distance from the first joint [m].
        limit_margin: Smallest distance to a joint limit along the path, as a share of that joint's
            range [-] (1 where every joint is unbounded).
        limit_joint: The joint of that closest approach.
        gravity_share: Largest |g_j| / effort limit along the path [-].
        gravity_joint: The joint of that largest load.
        residual: Largest inverse-kinematics miss [m] (for a pose task, the larger of the position
            miss and the orientation miss times the reach).
        turn_residual: Largest orientation miss [rad] (0 for a position task).
    """

    sigma_min: float
    sigma_start: float
    reach_margin: float
    limit_margin: float
    limit_joint: str
    gravity_share: float
    gravity_joint: str
    residual: float
    turn_residual: float = 0.0

    def problem(self, reach: float) -> str | None:
        """Why a run along this path should not start, or None."""
        if self.residual > RESIDUAL_SHARE * reach:
            if self.turn_residual * reach >= self.residual:
                return (
                    "the arm cannot turn the tool as asked (inverse kinematics misses the "
                    f"orientation by {np.degrees(self.turn_residual):.3g}°)"
                )
            return f"the arm cannot follow it (inverse kinematics misses by {self.residual:.3g} m)"
        if self.limit_margin < 0:
            return f"following it takes joint {self.limit_joint!r} past its limit"
        if self.sigma_min < CONDITIONING_SHARE * self.sigma_start:
            return (
                f"the arm passes near a singularity along it (σ_min(J) falls to "
                f"{self.sigma_min:.3g} m/rad from {self.sigma_start:.3g} at the start)"
            )
        return None


def follow(robot, q0: np.ndarray, positions: np.ndarray, iterations: int = 8) -> tuple:
    """Joint positions that put the tool at each of ``positions`` (N, m) [m], from q0 on.

    Damped least squares; on a redundant arm the self-motion is pulled back toward q0. For a pose
    task the orientation rows are held too (errors on SO(3)). Returns the joint path (N, n), the
    miss at each point (N,): of the position [m], or for a pose task the larger of the position
    miss [m] and the orientation miss times the reach [m], and the orientation miss (N,) [rad].
    """

    p, scale = robot.position_rows, reach(robot)[1]
    q = np.array(q0, dtype=float)
    path, misses = np.empty((len(positions), robot.n)), np.empty(len(positions))
    turns = np.zeros(len(positions))
    for k, target in enumerate(positions):
        for _ in range(iterations):
            x, jacobian = robot.kinematics(q)
            error = robot.task_difference(target, x)
            if np.linalg.norm(error) < 1e-9:
                break
            damping = 1e-6 * np.trace(jacobian @ jacobian.T)
            pseudo = jacobian.T @ np.linalg.inv(jacobian @ jacobian.T + damping * np.eye(robot.m))
            q = q + pseudo @ error + 0.2 * (q0 - q - pseudo @ (jacobian @ (q0 - q)))
        path[k] = q
        miss = robot.task_difference(target, robot.position(q))
        turns[k] = float(np.sqrt(np.sum(miss[p:] ** 2)))
        misses[k] = max(np.linalg.norm(miss[:p]), scale * turns[k])
    return path, misses, turns


@staged("path check")
def check_path(robot, q0: np.ndarray, trajectory: Trajectory, duration: float) -> PathCheck:
    """Follow ``trajectory`` over ``duration`` [s] (one period of a circle is enough) from q0."""

    circle = trajectory.position if isinstance(trajectory, PoseTrajectory) else trajectory
    periodic = isinstance(circle, Circle) and (
        circle is trajectory or isinstance(trajectory.orientation, ConstantOrientation)
    )
    span = min(duration, circle.period) if periodic else duration
    times = np.linspace(0.0, span, SAMPLES + 1)
    positions = robot.task_samples(trajectory.sample(times)).position
    path, misses, turns = follow(robot, q0, positions)
    centre, radius = reach(robot)
    rows = [{"x": 0, "y": 1, "z": 2}[axis] for axis in robot.axes]
    farthest = float(
        np.max(np.linalg.norm(positions[:, : robot.position_rows] - centre[rows], axis=1))
    )
    sigma = [np.linalg.svd(robot.jacobian(q), compute_uv=False)[-1] for q in path]
    range_ = robot.upper_limits - robot.lower_limits
    bounded = np.isfinite(range_)
    if np.any(bounded):
        nearer = np.minimum(path - robot.lower_limits, robot.upper_limits - path)[:, bounded]
        shares = nearer / range_[bounded]
        k = np.unravel_index(np.argmin(shares), shares.shape)[1]
        limit_margin, limit_joint = (
            float(shares.min()),
            robot.joint_names[np.flatnonzero(bounded)[k]],
        )
    else:
        limit_margin, limit_joint = 1.0, ""
    loads = np.array([np.abs(robot.gravity(q)) / robot.effort_limits for q in path])
    heaviest = int(np.argmax(loads.max(axis=0)))
    return PathCheck(
        sigma_min=float(min(sigma)),
        sigma_start=float(np.linalg.svd(robot.jacobian(q0), compute_uv=False)[-1]),
        reach_margin=radius - farthest,
        limit_margin=limit_margin,
        limit_joint=limit_joint,
        gravity_share=float(loads.max()),
        gravity_joint=robot.joint_names[heaviest],
        residual=float(misses.max()),
        turn_residual=float(turns.max()),
    )


def with_orientation(robot, trajectory: Trajectory, q0: np.ndarray) -> Trajectory:
    """For a pose task, ``trajectory`` (of the tool's position) at the tool's orientation at q0;
    for a position task, ``trajectory`` itself."""
    if robot.m == robot.position_rows:
        return trajectory
    return PoseTrajectory(trajectory, ConstantOrientation(pin.log3(robot.tool_rotation(q0))))


def default_radius(robot) -> float:
    """A tenth of the arm's reach, at most :data:`MAX_RADIUS` [m]."""

    return min(MAX_RADIUS, RADIUS_SHARE * reach(robot)[1])


def circle_planes(m: int) -> list[tuple[int, int]]:
    """Ordered pairs (u, v) of task rows that can span a circle, planes holding the last axis first.

    For a position task xyz that puts the vertical planes x–z and y–z before x–y.
    """
    pairs = list(permutations(range(m), 2))
    return sorted(pairs, key=lambda pair: (m - 1 not in pair, pair))


@staged("path placement")
def place_line(robot, q0: np.ndarray, duration: float = LINE_DURATION) -> tuple:
    """The default path of a one-axis task: a minimum-jerk move of :func:`default_radius` along the
    axis, toward whichever side the arm follows better; returns it and its check.

    Raises:
        TrajectoryError: if the arm can follow neither.
    """

    start = robot.position(q0)[: robot.position_rows]
    best, reasons = None, []
    for sign in (-1.0, 1.0):
        line = MinimumJerkLine(start, start + sign * default_radius(robot), duration)
        line = with_orientation(robot, line, q0)
        check = check_path(robot, q0, line, duration)
        problem = check.problem(reach(robot)[1])
        if problem is not None:
            reasons.append(problem)
        elif best is None or check.sigma_min > best[1].sigma_min:
            best = (line, check)
    if best is None:
        raise TrajectoryError(f"no line along {robot.axes!r} suits {robot.name}: {reasons[-1]}")
    return best


def _better(check: PathCheck, than: PathCheck) -> bool:
    """Whether a path is better than another: clear of the limits by :data:`LIMIT_CLEARANCE`
    first, then the larger smallest σ_min(J) along it."""
    clear = check.limit_margin >= LIMIT_CLEARANCE
    if clear != (than.limit_margin >= LIMIT_CLEARANCE):
        return clear
    return check.sigma_min > than.sigma_min


@staged("path placement")
def place_circle(
    robot, q0: np.ndarray, radius: float | None = None, period: float = PERIOD
) -> tuple[Circle, PathCheck]:
    """The circle through the tool at q0 that the arm follows best, and its check.

    Args:
        radius: The radius [m]; None for :func:`default_radius`, halved if no plane passes.
        period: Time for one turn [s].

    Raises:
        TrajectoryError: if no plane and (for the default radius) no halving gives a path the arm
            can follow, inside its limits, away from singularities.
    """

    if robot.position_rows < 2:
        raise TrajectoryError(
            f"a circle needs two task axes, the task {robot.axes!r} has one: use a line"
        )
    _, reach_radius = reach(robot)
    start = robot.position(q0)[: robot.position_rows]
    radii = (
        [radius]
        if radius is not None
        else [default_radius(robot) / 2**k for k in range(HALVINGS + 1)]
    )
    eye = np.eye(robot.position_rows)
    reasons = []
    for size in radii:
        best = None
        for u, v in circle_planes(robot.position_rows):
            circle = Circle.starting_at(start, size, period, eye[u], eye[v])
            circle = with_orientation(robot, circle, q0)
            check = check_path(robot, q0, circle, period)
            if check.problem(reach_radius) is None and (best is None or _better(check, best[1])):
                best = (circle, check)
            elif check.problem(reach_radius) is not None:
                reasons.append(check.problem(reach_radius))
        if best is not None:
            return best
    sizes = f"{radii[0]:.3g}" if len(radii) == 1 else f"{radii[-1]:.3g}–{radii[0]:.3g}"
    raise TrajectoryError(
        f"no circle of radius {sizes} m through the start posture suits "
        f"{robot.name}: {reasons[-1]}; give a path (--trajectory, --radius) or another start (--q0)"
    )
