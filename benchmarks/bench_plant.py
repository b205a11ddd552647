"""What a control step costs on each plant: Pinocchio's RK4 against MuJoCo's step (docs/performance.md).

    python benchmarks/bench_plant.py [--repeats 5] [--duration 5]

Per preset arm (planar3r's paper scenario, Panda, UR5, xArm7 on their preset scenarios, default
strategy), timed in this process, alternately, ``--repeats`` times each, medians:

* the plant's step alone (``plant.step`` with the gravity torque of the start held, ``--duration``
  simulated seconds at 1 ms): Pinocchio's RK4 (four ABA calls), MuJoCo's implicitfast and MuJoCo's
  rk4;
* the whole run of the scenario (the closed loop, logging, Ω and verdict: ``PreparedRun.run``) on
  the Pinocchio plant (the scenario's integrator: RK4, or ``implicit`` where the URDF's friction is
  too stiff for RK4 at 1 ms, the xArm7's) and on the MuJoCo plant (implicitfast), per control step,
  and their ratio (median of the per-repeat ratios; below 1: the MuJoCo run is cheaper).
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings

import numpy as np
from environment import environment_line

from nnac.model.catalog import preset_names
from nnac.setup.overrides import apply_overrides
from nnac.setup.presets import scenario_for
from nnac.sim.plant_options import PlantOptions
from nnac.sim.plants import make_plant


def plant_steps(prepared, engine: str, integrator: str, steps: int) -> float:
    """Wall time [s] of ``steps`` plant steps at the start posture's gravity torque."""
    robot = prepared.robot
    plant = make_plant(robot, prepared.scenario.period, PlantOptions(engine=engine),
                       integrator=integrator)  # fmt: skip
    q, qd = prepared.q0.copy(), np.zeros(robot.n)
    tau = robot.ground_truth.gravity(q)
    start = time.perf_counter()
    for k in range(steps):
        q, qd = plant.step(q, qd, tau, k * 1e-3)
    return time.perf_counter() - start


def run_time(scenario) -> tuple[float, int]:
    """Wall time [s] of one prepared run (the preparation not timed) and its steps."""
    prepared = scenario.prepare()
    start = time.perf_counter()
    log = prepared.run()
    return time.perf_counter() - start, log.t.size - 1


def main() -> None:
    print(environment_line(), flush=True)
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--duration", type=float, default=5.0, help="simulated seconds per run")
    args = parser.parse_args()
    rows = [
        "| arm | n | plant step: Pinocchio RK4 [µs] | MuJoCo implicitfast [µs] | MuJoCo rk4 [µs] "
        "| run on Pinocchio [µs/step] (integrator) | run on MuJoCo [µs/step] | MuJoCo / Pinocchio |",
        "|---|---|---|---|---|---|---|---|",
    ]
    print("\n".join(rows), flush=True)
    for name in preset_names():
        base = apply_overrides(scenario_for(name), {"simulation": {"duration": args.duration}})
        on_mujoco = apply_overrides(base, {"plant": {"engine": "mujoco"}})
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            prepared = base.prepare()
            steps = round(args.duration / base.period)
            plant = {"pin": [], "mj": [], "mj_rk4": []}
            runs = {"pin": [], "mj": []}
            for _ in range(args.repeats):
                plant["pin"].append(plant_steps(prepared, "pinocchio", "rk4", steps))
                plant["mj"].append(plant_steps(prepared, "mujoco", "implicitfast", steps))
                plant["mj_rk4"].append(plant_steps(prepared, "mujoco", "rk4", steps))
                runs["pin"].append(run_time(base)[0])
                runs["mj"].append(run_time(on_mujoco)[0])
        per = {k: statistics.median(v) / steps * 1e6 for k, v in plant.items()}
        run = {k: statistics.median(v) / steps * 1e6 for k, v in runs.items()}
        ratio = statistics.median(m / p for p, m in zip(runs["pin"], runs["mj"]))
        rows.append(
            f"| {name} | {prepared.robot.n} | {per['pin']:.1f} | {per['mj']:.1f} | "
            f"{per['mj_rk4']:.1f} | {run['pin']:.1f} ({prepared.integrator}) | {run['mj']:.1f} | "
            f"{ratio:.2f} |"
        )
        print(rows[-1], flush=True)


if __name__ == "__main__":
    main()
