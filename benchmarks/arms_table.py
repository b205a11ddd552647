"""Every catalog arm under both strategies on its preset scenario: the table of docs/any_arm.md (written to docs/arms_table.md).

    python benchmarks/arms_table.py [--duration 20] [--out docs/arms_table.md]

For each arm (planar3r with the paper's scenario; Panda, UR5 and xArm7 with the presets of
``nnac.setup.presets.ROBOT_PRESETS``) and each strategy: RMS tool error over the last 5 s, peak |τ| as a
fraction of the URDF effort limit (and the steps the limit clipped), the steps the plant held a joint
at a position limit, the run's verdict (:mod:`nnac.sim.verdict`), max |h| over the last 5 s, the mean
and max of the strategy-2 criterion Ω along the run (evaluated on strategy 1's joints too, so the two
rows compare), and wall time per simulated second. Writes the markdown table and prints it.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from environment import environment_line, table_header

from nnac.model.catalog import preset_names
from nnac.setup.presets import scenario_for


def row(name: str, kind: str, scenario) -> str:
    scenario = scenario.with_strategy(kind)
    robot = scenario.robot()
    start = time.perf_counter()
    log = scenario.run()
    wall = time.perf_counter() - start
    criterion = scenario.criterion(robot)
    omega = np.array([criterion.value(q) for q in log.q])
    torque = np.max(np.abs(log.tau) / robot.effort_limits)
    h = "—" if log.h is None else f"{np.abs(log.h[log.window(5.0)]).max():.1e}"
    return (
        f"| {name} | {kind} | {log.status} | {log.rms_error() * 1e3:.2f} | {torque:.2f} "
        f"({int(log.saturated.sum())}) | {int(log.stopped.sum())} | {h} | {omega.mean():.3g} | "
        f"{omega.max():.3g} | {wall / log.duration:.3f} |"
    )


def main() -> None:
    print(environment_line(), flush=True)
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--out", type=Path, default=Path("docs/arms_table.md"))
    args = parser.parse_args()
    lines = [
        "| arm | strategy | verdict | RMS error, last 5 s [mm] | peak \\|τ\\| / limit (clipped steps) "
        "| steps at a joint limit | max \\|h\\|, last 5 s | mean Ω | max Ω | wall s per sim s |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name in preset_names():
        scenario = replace(scenario_for(name), duration=args.duration)
        for kind in ("cartesian", "augmented"):
            lines.append(row(name, kind, scenario))
            print(lines[-1], flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(table_header() + lines) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
