"""Pose tasks on arms nobody tuned: every arm of nnac.model.collection with the joints for one, and random
arms, both strategies, nothing but the URDF.

    python benchmarks/pose_collection.py [--random 30] [--duration 20] [--out docs/pose_collection.md]

Each arm with at least 6 joints runs ``--task pose`` and each with at least 5 ``--task pose5``, as
``nnac run --urdf FILE --tool FRAME --task TASK --strategy both`` would (strategy 2 where the task
leaves redundancy). A run passes when it completes with an RMS position error over the last 5 s of
at most 10 mm (5 mm under 0.5 m of reach), an RMS orientation (pose5: approach-axis) error of at
most 1°, and fewer than 1 % of its steps clipped or held at a joint limit. Writes the markdown table
with the counts and prints each row as it comes.
"""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np
from collection_runs import arguments, arm_rows, arms, write_table
from environment import environment_line

from nnac.exceptions import NnacError, SimulationDivergedError
from nnac.setup.overrides import apply_overrides
from nnac.setup.presets import scenario_for

TASKS = ("pose", "pose5")


def run_arm(entry, duration: float) -> list[dict]:
    """Every pose task the arm has joints for, under both strategies where it can."""
    rows = []
    for task in TASKS:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            table = {"robot": {"tool": entry.tool, "axes": "xyz", "task": task}}
            base = replace(apply_overrides(scenario_for(str(entry.urdf)), table), duration=duration)
            try:
                robot = base.robot()
            except NnacError:
                continue  # fewer joints than the task's rows, or axes it cannot move along
            kinds = ("cartesian", "augmented") if robot.n > robot.m else ("cartesian",)
            for kind in kinds:
                rows.append(_run(entry.name, task, kind, base.with_strategy(kind), robot.n))
    return rows


def _run(name: str, task: str, kind: str, scenario, n: int) -> dict:
    row = {"arm": name, "task": task, "strategy": kind, "n": n}
    try:
        prepared = scenario.prepare()
    except NnacError as error:
        return {**row, "refused": str(error)}
    try:
        log = prepared.run()
        status = log.status
    except SimulationDivergedError as error:
        log, status = error.log, "diverged"
    return {
        **row, "status": status, "reach": prepared.start.reach,
        "rms_mm": log.rms_error(5.0) * 1e3,
        "rms_deg": float(np.degrees(log.rms_orientation_error(5.0))),
        "clipped": 100 * log.saturated.mean(), "stopped": 100 * log.stopped.mean(),
    }  # fmt: skip


def verdict(row: dict) -> str:
    """'pass', or what failed."""
    if "refused" in row:
        return "refused"
    tolerance = 5.0 if row["reach"] < 0.5 else 10.0
    problems = [row["status"]] if row["status"] not in ("complete", "degraded") else []
    problems += [f"RMS > {tolerance:g} mm"] if row["rms_mm"] > tolerance else []
    problems += ["orientation > 1°"] if row["rms_deg"] > 1.0 else []
    problems += ["≥ 1 % clipped"] if row["clipped"] >= 1.0 else []
    problems += ["≥ 1 % at a joint limit"] if row["stopped"] >= 1.0 else []
    return ", ".join(problems) or "pass"


def markdown(row: dict) -> str:
    if "refused" in row:
        return f"| {row['arm']} | {row['task']} | {row['strategy']} | refused: {row['refused'][:120]} |||||||"
    return (
        f"| {row['arm']} | {row['task']} | {row['strategy']} | {row['n']} | {row['rms_mm']:.2f} | "
        f"{row['rms_deg']:.3f} | {row['clipped']:.1f} | {row['stopped']:.1f} | {verdict(row)} |"
    )


def main() -> None:
    print(environment_line(), flush=True)
    args = arguments(__doc__.splitlines()[0], "docs/pose_collection.md")
    entries = arms(args)
    lines = [
        "| arm | task | strategy | n | RMS position, last 5 s [mm] | RMS orientation, last 5 s [°] "
        "| clipped [%] | at a joint limit [%] | result |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    counts: dict[tuple[str, str], list[int]] = {}
    for rows in arm_rows(run_arm, entries, args):
        for row in rows:
            lines.append(markdown(row))
            tally = counts.setdefault((row["task"], row["strategy"]), [0, 0])
            tally[0] += verdict(row) == "pass"
            tally[1] += 1
            print(lines[-1], flush=True)
    summary = [
        f"{task}, {strategy}: {passed} of {total} runs pass"
        for (task, strategy), (passed, total) in sorted(counts.items())
    ]
    lines += ["", "; ".join(summary) + f" ({len(entries) - args.random} arms of example-robot-data, "
              f"{args.random} random; {args.duration:g} s each)"]  # fmt: skip
    print(lines[-1])
    write_table(args.out, lines)


if __name__ == "__main__":
    main()
