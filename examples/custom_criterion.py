"""Strategy 2 with a criterion of your own: keep the planar arm's elbow (joint 2) near 1.2 rad.

    python examples/custom_criterion.py [--duration 20] [--out results/custom_criterion]

A criterion subclasses RedundancyCriterion with value(q) and gradient(q); the Hessian defaults to
finite differences of the gradient.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from nnac import (
    AugmentedTask,
    CartesianTask,
    NeuralAdaptiveController,
    NeuralGains,
    Robot,
    simulate,
)
from nnac.output import plots
from nnac.tasks.criteria import RedundancyCriterion
from nnac.trajectories import Circle


class ElbowAt(RedundancyCriterion):
    """Ω = ½ (q₂ − target)²: the self-motion brings joint 2 to ``target`` [rad]."""

    def __init__(self, target: float):
        self.target = target

    def value(self, q: np.ndarray) -> float:
        return 0.5 * (q[1] - self.target) ** 2

    def gradient(self, q: np.ndarray) -> np.ndarray:
        gradient = np.zeros_like(q)
        gradient[1] = q[1] - self.target
        return gradient


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0, help="simulated time [s]")
    parser.add_argument("--out", type=Path, default=Path("results/custom_criterion"))
    args = parser.parse_args()

    robot = Robot.load("planar3r")
    q0 = robot.start_posture
    circle = Circle.starting_at(robot.position(q0), radius=0.2, period=5.0)
    task = AugmentedTask(CartesianTask(robot, circle), ElbowAt(1.2))
    controller = NeuralAdaptiveController(NeuralGains(h_kv=10.0, h_lam=5.0))  # the h row's gains
    log = simulate(task, controller, q0, duration=args.duration)
    print(f"RMS tool error over the last 5 s: {log.rms_error() * 1e3:.2f} mm")
    print(f"joint 2: {log.q[0, 1]:.3f} rad at the start, {log.q[-1, 1]:.3f} rad at the end")
    print(f"h at the end: {log.h[-1, 0]:.2e}")
    log.save(args.out / "log")
    print(f"wrote {plots.plot_configurations(log, robot, args.out / 'configurations.png')}")


if __name__ == "__main__":
    main()
