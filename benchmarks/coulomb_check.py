"""Whether the URDF's Coulomb friction is what separates the two plants on an arm (docs/mujoco.md).

    python benchmarks/coulomb_check.py [z1 talos_left_arm ...] [--duration 20]

The Pinocchio plant smooths dry friction as f·tanh(q̇/0.1 rad/s); MuJoCo's frictionloss is a
constraint that holds a joint still below its friction torque. For each arm named, the default
scenario runs on both plants twice: with the URDF as it is, and with a copy of it whose
``friction`` attributes are 0 (its damping kept). Prints the RMS error over the last 5 s on each
plant and their ratio, MuJoCo / Pinocchio.
"""

from __future__ import annotations

import argparse
import re
import tempfile
import warnings
from pathlib import Path

from environment import environment_line

from nnac import Robot
from nnac.model import catalog
from nnac.setup.overrides import apply_overrides
from nnac.setup.presets import scenario_for


def ratio(name: str, robot: Robot, duration: float) -> str:
    """Status and RMS [mm] on each plant, and the ratio, for arm ``name``'s scenario on ``robot``."""
    rms, status = {}, {}
    for engine in ("pinocchio", "mujoco"):
        scenario = apply_overrides(scenario_for(name), {"simulation": {"duration": duration},
                                                        "plant": {"engine": engine}})  # fmt: skip
        log = scenario.prepare(robot).run()
        rms[engine], status[engine] = log.rms_error(5.0) * 1e3, log.status
    return (f"{status['pinocchio']}/{status['mujoco']}, RMS {rms['pinocchio']:.3g} / "
            f"{rms['mujoco']:.3g} mm, ratio {rms['mujoco'] / rms['pinocchio']:.2f}")  # fmt: skip


def main() -> None:
    print(environment_line(), flush=True)
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("arms", nargs="*", default=["z1", "talos_left_arm"])
    parser.add_argument("--duration", type=float, default=20.0)
    args = parser.parse_args()
    folder = Path(tempfile.mkdtemp(prefix="nnac-coulomb-"))
    warnings.simplefilter("ignore")
    for name in args.arms:
        nominal = Robot.load(name)
        text = Path(catalog.resolve(name).urdf).read_text(encoding="utf-8")
        copy = folder / f"{name}.urdf"
        copy.write_text(re.sub(r'friction="[^"]*"', 'friction="0"', text), encoding="utf-8")
        frictionless = Robot(copy, tool_frame=nominal.tool_frame, axes=nominal.axes)
        print(f"{name}: URDF as given: {ratio(name, nominal, args.duration)}; Coulomb friction 0: "
              f"{ratio(name, frictionless, args.duration)}", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
