"""Tasks: what maps the measured joint state to the controlled coordinates, and what they should do.

A task turns q into the task coordinates x and the task Jacobian J (what a real controller measures or
computes from the arm's kinematics), and carries the desired trajectory. The controller takes whatever
task it is given and never asks which strategy runs.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from nnac.exceptions import ConfigurationError, TrajectoryError
from nnac.robot import Robot
from nnac.trajectories import DesiredSamples, Trajectory


class CartesianTask:
    """Track a trajectory with the tool frame's position along the robot's task axes.

    Args:
        robot: The arm; its ``axes`` define the task coordinates x ∈ Rᵐ.
        trajectory: The desired x_d(t), of dimension m.

    Raises:
        ConfigurationError: if the trajectory's dimension is not the task's.
    """

    def __init__(self, robot: Robot, trajectory: Trajectory):
        if trajectory.dimension != robot.m:
            raise ConfigurationError(
                "trajectory",
                f"has {trajectory.dimension} coordinates but the task {robot.axes!r} has {robot.m}",
            )
        self.robot = robot
        self.trajectory = trajectory
        self.dimension = robot.m

    def measure(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """x(q) [m], shape (m,), and J(q) [m/rad], shape (m, n)."""
        return self.robot.kinematics(q)

    def desired(self, times: np.ndarray) -> DesiredSamples:
        """The desired trajectory sampled at ``times`` [s]; checked to stay within reach.

        Raises:
            TrajectoryError: if a desired point lies beyond the arm's reach.
        """
        samples = self.trajectory.sample(times)
        check_reachable(self.robot, samples.position, times)
        return samples


def reach(robot: Robot) -> tuple[np.ndarray, float]:
    """A sphere that contains every position the tool can take: centre (3,) [m] and radius [m].

    The centre is the first joint's origin; the radius adds up the distances between successive joint
    origins, the tool frame's offset from the last joint, and the travel of prismatic joints.
    """
    model = robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    centre = data.oMi[1].translation.copy()
    radius = 0.0
    for joint_id in range(2, model.njoints):
        radius += float(np.linalg.norm(model.jointPlacements[joint_id].translation))
    radius += float(np.linalg.norm(model.frames[robot.tool_frame_id].placement.translation))
    for index, joint in enumerate(model.joints[1:]):
        if "Prismatic" in joint.shortname() or joint.shortname().startswith("JointModelP"):
            travel = max(abs(robot.lower_limits[index]), abs(robot.upper_limits[index]))
            if np.isfinite(travel):
                radius += travel
    return centre, radius


def check_reachable(robot: Robot, positions: np.ndarray, times: np.ndarray) -> None:
    """Raise :class:`TrajectoryError` at the first desired position beyond the arm's reach.

    Args:
        positions: Desired task positions [m], shape (N, m).
        times: Their times [s], shape (N,).
    """
    centre, radius = reach(robot)
    rows = [{"x": 0, "y": 1, "z": 2}[axis] for axis in robot.axes]
    distance = np.linalg.norm(positions - centre[rows], axis=1)
    outside = np.flatnonzero(distance > radius * (1 + 1e-9))
    if outside.size:
        k = outside[0]
        raise TrajectoryError(
            f"the desired position {positions[k].round(4).tolist()} m at t = {times[k]:.3f} s is "
            f"{distance[k]:.3f} m from the first joint, beyond the reach of {robot.name} "
            f"({radius:.3f} m)"
        )
