"""The paper's section 4 run through the library API: build, simulate, report, plot.

python examples/paper_circle.py [--duration 20] [--out results/paper_circle]
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

from nnac.output import plots
from nnac.setup.scenario import default_scenario


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0, help="simulated time [s]")
    parser.add_argument("--out", type=Path, default=Path("results/paper_circle"))
    args = parser.parse_args()

    scenario = replace(default_scenario(), duration=args.duration)
    robot = scenario.robot()
    log = scenario.run()
    frozen = replace(scenario, adaptation=False).run()
    print(f"RMS error over the last 5 s: {log.rms_error() * 1e3:.2f} mm with adaptation, "
          f"{frozen.rms_error() * 1e3:.2f} mm without")  # fmt: skip
    print(f"‖θ̂‖: {log.theta_norm[0]:.2f} → {log.theta_norm[-1]:.2f}")
    log.save(args.out / "log")
    for written in (
        plots.plot_tool_path(log, args.out / "tool_path.png"),
        plots.plot_configurations(log, robot, args.out / "configurations.png"),
        plots.plot_tracking_error(log, args.out / "tracking_error.png"),
    ):
        print(f"wrote {written}")


if __name__ == "__main__":
    main()
