"""The same runs on both plants, nothing tuned: the table of docs/mujoco.md (docs/plant_table.md).

    python benchmarks/plant_comparison.py [--duration 20] [--jobs 2] [--out docs/plant_table.md]

Each preset arm (planar3r's paper scenario, Panda, UR5, xArm7) and ten arms of example-robot-data (the
first ten of the catalog that are neither a preset nor a ``_limited`` variant) run their default
scenario (``nnac run --robot NAME``: the default strategy, derived gains) once on Pinocchio's plant
and once on MuJoCo's (``--plant mujoco``: implicitfast at the same 1 ms, no mismatch). For each: the
status, the RMS tool error over the last 5 s on each plant, their ratio (MuJoCo / Pinocchio; the
target is ≤ 1.5). An arm MuJoCo refuses to load (the load-time cross-check) gets the one-line
reason. What a step costs on each plant is benchmarks/bench_plant.py's (timed alone, medians).
"""

from __future__ import annotations

import argparse
import warnings
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from environment import environment_line, table_header

from nnac.exceptions import NnacError
from nnac.model.catalog import example_robot_data_names, preset_names
from nnac.setup.overrides import apply_overrides
from nnac.setup.presets import scenario_for

#: How many arms of the collection besides the presets.
COLLECTION_ARMS = 10


def arm_names() -> list[str]:
    """The presets, then the first :data:`COLLECTION_ARMS` other distinct catalog arms."""
    presets = preset_names()
    others = [name for name in example_robot_data_names()
              if name not in presets and not name.endswith("_limited")]  # fmt: skip
    return presets + others[:COLLECTION_ARMS]


def run(name: str, engine: str, duration: float) -> dict:
    """One run of arm ``name``'s default scenario on ``engine``: status, RMS, strategy."""
    scenario = apply_overrides(scenario_for(name), {"simulation": {"duration": duration},
                                                    "plant": {"engine": engine}})  # fmt: skip
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            prepared = scenario.prepare()
            log = prepared.run()
        except NnacError as error:
            return {"status": "refused", "reason": str(error)[:200]}
    return {"status": log.status, "rms_mm": log.rms_error(5.0) * 1e3, "n": prepared.robot.n,
            "strategy": prepared.scenario.strategy_choice(prepared.robot)[0]}  # fmt: skip


def row(name: str, duration: float) -> str:
    """The table row of one arm."""
    pin, mj = run(name, "pinocchio", duration), run(name, "mujoco", duration)
    if mj["status"] == "refused" or pin["status"] == "refused":
        which = mj if mj["status"] == "refused" else pin
        return f"| {name} | | | {pin['status']} | {mj['status']}: {which['reason']} | | | |"
    ratio = mj["rms_mm"] / pin["rms_mm"]
    return (
        f"| {name} | {pin['n']} | {pin['strategy']} | {pin['status']} | {mj['status']} | "
        f"{pin['rms_mm']:.3g} | {mj['rms_mm']:.3g} | {ratio:.2f} |"
    )


def main() -> None:
    print(environment_line(), flush=True)
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("docs/plant_table.md"))
    args = parser.parse_args()
    names = arm_names()
    lines = [
        f"Default scenario of each arm, {args.duration:g} s at 1 ms, no tuning; RMS over the last "
        "5 s; ratio = MuJoCo / Pinocchio (target ≤ 1.5).",
        "",
        "| arm | n | strategy | Pinocchio | MuJoCo | RMS Pinocchio [mm] | RMS MuJoCo [mm] | ratio |",
        "|---|---|---|---|---|---|---|---|",
    ]
    with ProcessPoolExecutor(args.jobs) as pool:
        for line in pool.map(row, names, [args.duration] * len(names)):
            print(line, flush=True)
            lines.append(line)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(table_header() + lines) + "\n", encoding="utf-8")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
