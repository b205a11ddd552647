"""Tasks: what maps the measured joint state to the controlled coordinates, and what they should do.

A task turns q into the task coordinates x and the task Jacobian J (what a real controller measures or
computes from the arm's kinematics), and carries the desired trajectory. The controller takes whatever
task it is given and never asks which strategy runs. A task whose per-step quantities are logged (h
and Ω for strategy 2) is also :class:`Logged`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Protocol, runtime_checkable

import numpy as np

from nnac.checks import shown
from nnac.exceptions import ConfigurationError, TrajectoryError
from nnac.model.orientation import rotation_difference
from nnac.model.reach import reach
from nnac.model.robot import Robot
from nnac.model.task_kinematics import TaskKinematics
from nnac.trajectories import DesiredSamples, Trajectory
from nnac.trajectories.base import checked_samples


class Task(ABC):
    """What the controller controls: q ↦ (X, J_X), with X's desired trajectory.

    Attributes:
        robot: The arm as its controller knows it: its kinematics only
            (:class:`~nnac.model.task_kinematics.TaskKinematics`, no model of its dynamics).
        dimension: m, the number of controlled coordinates (rows of X).
        tool_dimension: How many leading rows of X are the tool's coordinates (the log's x).
    """

    robot: TaskKinematics
    dimension: int
    tool_dimension: int
    #: Whether :meth:`relative` changes the signals (a pose task's orientation rows); the loop
    #: calls it only then.
    relative_rows: bool = False

    def reset(self, q0: np.ndarray) -> None:  # noqa: B027 (a stateless task needs nothing)
        """Prepare for a run that starts at q0 [rad] (a task with memory clears it here)."""

    @abstractmethod
    def measure(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """X(q), shape (m,), and its Jacobian ∂X/∂q, shape (m, n).

        Called exactly once per control step: a task with memory (the aligned null space of
        strategy 2) advances it here.
        """

    def relative(self, x: np.ndarray, xd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The measured X and the desired X_d of one step, (m,) each, as the controller sees them.

        Rows whose error is not a plain difference (orientation) come back as the error itself
        against zero, so that x − x_d is the error the controller must drive to zero. The default
        leaves both unchanged.
        """
        return x, xd

    def peek(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """What :meth:`measure` would return at q, without advancing the task's memory.

        The default suits a task without memory; a task with memory overrides it.
        """
        return self.measure(q)

    @abstractmethod
    def desired(self, times: np.ndarray) -> DesiredSamples:
        """X_d, Ẋ_d, Ẍ_d sampled at ``times`` [s], each (N, m).

        Raises:
            TrajectoryError: if a desired point cannot be reached.
        """

    def replace_trajectory(self, trajectory: Trajectory) -> None:
        """Follow ``trajectory`` from now on (its time 0 is when the caller says).

        Raises:
            ConfigurationError: if the task has no trajectory to replace, or for one of another
                dimension.
        """
        raise ConfigurationError(type(self).__name__, "has no trajectory to replace")

    def to_dict(self) -> dict:
        """A JSON-serialisable description for the run's metadata."""
        return {"kind": type(self).__name__}


@runtime_checkable
class Logged(Protocol):
    """A task with per-step quantities for the log (strategy 2: h and Ω)."""

    def log_fields(self) -> dict[str, int | None]:
        """Names and sizes of what :attr:`log_vector` holds after each :meth:`Task.measure`.

        A size of None marks a scalar (logged as (N,)); an int k, a vector (logged as (N, k)).
        """

    @property
    def log_vector(self) -> np.ndarray:
        """The last measure's quantities, packed as :meth:`log_fields` says (flat)."""


class CartesianTask(Task):
    """Track a trajectory with the tool frame's position along the robot's task axes (and, for a
    robot with ``orientation="full"``, its orientation: a pose task).

    For a pose task the orientation rows the controller sees are e_o = log₃(R R_dᵀ) against zero
    (:meth:`relative`): the rotation vector that turns the desired orientation into the measured
    one, in world axes, continuous through any wrap of the rotation vectors; their rate is ω − ω_d
    to first order in e_o, with ω = J_ω q̇ from the angular rows of the world-aligned Jacobian.

    An axis task (``orientation="axis"``) holds the tool's approach axis with two rows of plain
    differences in its chart (:mod:`nnac.model.approach_axis`); its trajectory is a pose trajectory
    whose orientation columns :meth:`~nnac.model.robot.Robot.task_samples` turns into the axis rows.

    Args:
        robot: The arm; its ``axes`` (and ``orientation``) define the task coordinates x ∈ Rᵐ. Of a
            :class:`~nnac.model.robot.Robot` the task keeps its
            :attr:`~nnac.model.robot.Robot.task_kinematics` only.
        trajectory: The desired x_d(t), of dimension m (a
            :class:`~nnac.trajectories.PoseTrajectory` for a pose task).

    Raises:
        ConfigurationError: if the trajectory's dimension is not the task's.
    """

    def __init__(self, robot: Robot | TaskKinematics, trajectory: Trajectory):
        robot = robot.task_kinematics if isinstance(robot, Robot) else robot
        self.robot = robot
        self.dimension = self.tool_dimension = robot.m
        self.relative_rows = robot.orientation == "full"
        self.replace_trajectory(trajectory)

    def replace_trajectory(self, trajectory: Trajectory) -> None:
        """Follow ``trajectory`` (of the task's dimension m) from now on.

        Raises:
            ConfigurationError: for a trajectory of another dimension.
        """
        expected = 6 if self.robot.orientation == "axis" else self.robot.m  # a pose trajectory
        dimension = getattr(trajectory, "dimension", None)
        if isinstance(dimension, bool) or dimension != expected:
            raise ConfigurationError(
                "trajectory",
                f"has {shown(dimension)} coordinates but the task {self.robot.axes!r} takes "
                f"{expected}",
            )
        self.trajectory = trajectory

    def measure(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """x(q) [m], shape (m,), and J(q) [m/rad], shape (m, n)."""
        return self.robot.kinematics(q)

    def relative(self, x: np.ndarray, xd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Orientation rows as (e_o = log₃(R R_dᵀ), 0); position rows unchanged."""
        if not self.relative_rows:
            return x, xd
        p = self.robot.position_rows
        x, xd = x.copy(), xd.copy()
        x[p : self.tool_dimension] = rotation_difference(
            x[p : self.tool_dimension], xd[p : self.tool_dimension]
        )
        xd[p : self.tool_dimension] = 0.0
        return x, xd

    def desired(self, times: np.ndarray) -> DesiredSamples:
        """The desired trajectory sampled at ``times`` [s]; checked to be three arrays of real
        numbers of shape (N, dimension), finite (:func:`~nnac.trajectories.base.checked_samples`)
        and within reach.

        Raises:
            ConfigurationError: samples of another form. TrajectoryError: a desired point,
                velocity or acceleration that is not finite, or a point beyond the arm's reach.
        """
        raw = checked_samples(self.trajectory.sample(times), times, self.trajectory.dimension)
        samples = self.robot.task_samples(raw)
        check_reachable(self.robot, samples.position, times)
        return samples

    def to_dict(self) -> dict:
        return {
            "kind": "cartesian",
            "axes": self.robot.axes,
            "orientation": self.robot.orientation,
            "trajectory": self.trajectory.to_dict(),
        }


def check_reachable(
    robot: Robot | TaskKinematics, positions: np.ndarray, times: np.ndarray
) -> None:
    """Raise :class:`TrajectoryError` at the first desired position beyond the arm's reach.

    Args:
        positions: Desired task coordinates, shape (N, m): only the position rows [m] count.
        times: Their times [s], shape (N,).
    """
    centre, radius = reach(robot)
    rows = [{"x": 0, "y": 1, "z": 2}[axis] for axis in robot.axes]
    positions = np.asarray(positions)[:, : robot.position_rows]
    distance = np.linalg.norm(positions - centre[rows], axis=1)
    outside = np.flatnonzero(distance > radius * (1 + 1e-9))
    if outside.size:
        k = outside[0]
        raise TrajectoryError(
            f"the desired position {positions[k].round(4).tolist()} m at t = {times[k]:.3f} s is "
            f"{distance[k]:.3f} m from the first joint, beyond the reach of {robot.name} "
            f"({radius:.3f} m)"
        )
