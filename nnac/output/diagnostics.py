"""What the networks learned: their M̂*, Ĥ* along a run against the arm's true Cartesian model.

A diagnostic on a finished run (the ground-truth model is used here, never in the controller). The
truth is the paper's M* = J_e⁻ᵀ M J_e⁻¹ and H* = J_e⁻ᵀ H where J_e is square (strategy 2), and
Khatib's Λ and p for a redundant J (strategy 1), with H = g + friction.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from nnac.control import networks
from nnac.control.controllers import NetworkShape
from nnac.exceptions import ConfigurationError
from nnac.model.ground_truth import GroundTruth
from nnac.sim.log import SimulationLog
from nnac.tasks.cartesian import Task


class LearnedModelErrors(NamedTuple):
    """Relative errors of the learned Cartesian model at the log's snapshot times.

    Attributes:
        t: Snapshot times [s], (K,).
        inertia: ‖M̂* − M*‖_F / ‖M*‖_F, (K,).
        bias: ‖Ĥ* − H*‖ / ‖H*‖, (K,).
        inertia_scale: ‖M*‖_F [kg], (K,), to read the errors against.
        bias_scale: ‖H*‖ [N], (K,).
    """

    t: np.ndarray
    inertia: np.ndarray
    bias: np.ndarray
    inertia_scale: np.ndarray
    bias_scale: np.ndarray


def learned_model_errors(
    log: SimulationLog, task: Task, shape: NetworkShape, dynamics: GroundTruth | None = None
) -> LearnedModelErrors:
    """Evaluate the logged weights at the logged states and compare with the true model.

    Args:
        log: A run of the neural controller with ``snapshot_every`` set.
        task: The run's task, rebuilt (for strategy 2 its bases are aligned afresh along the
            snapshots, from the same start).
        shape: The controller's network shape.
        dynamics: The arm's ground truth (:attr:`nnac.model.robot.Robot.ground_truth`); by default
            rebuilt from the task's URDF (the task holds its kinematics only).

    Raises:
        ConfigurationError: if the log holds no snapshots of the weights.
    """
    if "state" not in log.snapshots:
        raise ConfigurationError("log", "has no weight snapshots: run with snapshot_every set")
    robot = task.robot
    dynamics = GroundTruth.of(robot) if dynamics is None else dynamics
    period = float(log.t[1] - log.t[0])
    rows = np.round(log.snapshots["t"] / period).astype(int)
    square = task.dimension == robot.n
    task.reset(log.q[0])
    errors = []
    for row, theta in zip(rows, log.snapshots["state"]):
        q, qd = log.q[row], log.qd[row]
        if square:
            _, jacobian = task.measure(q)  # aligned to the previous snapshot's basis
            inverse = np.linalg.inv(jacobian)
            true_inertia = inverse.T @ dynamics.mass_matrix(q) @ inverse
            true_bias = inverse.T @ dynamics.bias_torque(q, qd)
        else:
            model = dynamics.operational_space_model(q, qd)
            true_inertia, true_bias = model.inertia, model.bias
        weights = networks.NetworkWeights(robot.n, task.dimension, shape, theta.copy())
        learned = networks.evaluate(weights, q, qd)
        errors.append(
            (
                np.linalg.norm(learned.inertia - true_inertia) / np.linalg.norm(true_inertia),
                np.linalg.norm(learned.bias - true_bias) / np.linalg.norm(true_bias),
                np.linalg.norm(true_inertia),
                np.linalg.norm(true_bias),
            )
        )
    table = np.array(errors)
    return LearnedModelErrors(log.snapshots["t"], *table.T)
