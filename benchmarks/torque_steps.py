"""How much strategy 2's torque jumps from one control step to the next beside an obstacle.

Where the h rows' torque share α (``nnac.control.torque_share``) yields to the effort limits, α
falls within a step and rises at :data:`~nnac.control.torque_share.RELEASE_RATE`. This script runs
one sphere scene with ``rest_posture+clearance`` twice, with that rate and with α free to rise
within a step (the rate set to infinity, as the share was before it had one), and prints for each
the steps where some joint's torque changed by more than 1 and 10 N·m in one step, the largest
change, the logged steps with α < 1 (yielded, or rising back after), the RMS error over the last
5 s, the least clearance and the status.

    python benchmarks/torque_steps.py [--arm panda] [--sphere 0.091,0.041,0.823,0.03]
"""

from __future__ import annotations

import argparse
import math
import warnings
from dataclasses import replace

import numpy as np
from environment import environment_line

from nnac.control.controllers import neural_adaptive
from nnac.exceptions import SimulationDivergedError
from nnac.model.obstacles import obstacle_from_text
from nnac.setup.presets import scenario_for


def run_scene(arm: str, sphere: str, release: float) -> dict:
    """One run of the scene with α rising at ``release`` [1/s]; its torque steps and metrics.

    The rate is set where the controller reads it, ``neural_adaptive.RELEASE_RATE`` (the name it
    imported from :mod:`nnac.control.torque_share`), for this run only."""
    default = neural_adaptive.RELEASE_RATE
    neural_adaptive.RELEASE_RATE = release
    try:
        return _measure(arm, sphere)
    finally:
        neural_adaptive.RELEASE_RATE = default


def _measure(arm: str, sphere: str) -> dict:
    base = scenario_for(arm)
    scenario = replace(base, obstacles=(obstacle_from_text(f"sphere:{sphere}"),),
                       strategy={**base.strategy, "criterion": "rest_posture+clearance"})  # fmt: skip
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            log = scenario.run()
        except SimulationDivergedError as error:
            log = error.log
    jumps = np.abs(np.diff(log.tau, axis=0)).max(axis=1)  # the largest joint's change per step
    shares = log.diagnostics.get("h_torque_share")
    return {
        "over_1": int(np.sum(jumps > 1.0)), "over_10": int(np.sum(jumps > 10.0)),
        "largest": float(jumps.max()), "yielded": int(np.sum(shares < 1.0)) if shares is not None
        else 0, "steps": len(log.t), "rms_mm": 1e3 * log.rms_error(),
        "clearance_mm": 1e3 * float(log.clearance.min()), "status": log.status,
    }  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--arm", default="panda")
    parser.add_argument("--sphere", default="0.091,0.041,0.823,0.03", help="X,Y,Z,R [m]")
    args = parser.parse_args()
    rate = neural_adaptive.RELEASE_RATE
    print(environment_line())
    print(f"{args.arm}, sphere {args.sphere}, rest_posture+clearance\n")
    print(
        "| α rises at | steps > 1 N·m | steps > 10 N·m | largest step [N·m] | steps with α < 1 "
        "| RMS last 5 s [mm] | min clearance [mm] | status |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for label, release in ((f"{rate:g} 1/s (default)", rate), ("within a step", math.inf)):
        row = run_scene(args.arm, args.sphere, release)
        print(f"| {label} | {row['over_1']} | {row['over_10']} | {row['largest']:.1f} "
              f"| {row['yielded']} of {row['steps']} | {row['rms_mm']:.2f} "
              f"| {row['clearance_mm']:.1f} | {row['status']} |", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
