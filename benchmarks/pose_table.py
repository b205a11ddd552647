"""Pose tasks on the catalog arms that have the joints for one: the table and figure of docs/pose_tasks.md.

    python benchmarks/pose_table.py [--duration 20] [--out docs/pose_table.md]
                                    [--figure docs/pose_errors.png]

The full pose (``--task pose``, 6 rows): Panda and xArm7 (7 joints: one redundant) under both
strategies, UR5 (6 joints: none) under strategy 1. The axis task (``--task pose5``, 5 rows: the
rotation about the tool's approach axis left free): the three arms under both strategies. Each on
its preset: the vertical circle of radius 0.1 m and period 5 s at the start orientation, 20 s, gains
derived from the URDF. For each run: the verdict, the RMS position and orientation (for pose5: the
approach axis's) errors over the last 5 s, the clipped steps and the steps held at a joint limit.
Writes the markdown table and a figure of the full pose's position and orientation errors.
"""

from __future__ import annotations

import argparse
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
from environment import environment_line, table_header
from matplotlib.figure import Figure

from nnac.output.plots import save_figure
from nnac.setup.presets import scenario_for

RUNS = tuple((name, strategy, "pose") for name, strategy in (
    ("panda", "cartesian"), ("panda", "augmented"), ("xarm7", "cartesian"), ("xarm7", "augmented"),
    ("ur5", "cartesian"))) + tuple((name, strategy, "pose5") for name in ("panda", "xarm7", "ur5")
                                   for strategy in ("cartesian", "augmented"))  # fmt: skip


def run(name: str, strategy: str, task: str, duration: float):
    scenario = replace(scenario_for(name), task_kind=task, duration=duration)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # strategy 1's self-motion warning: the table shows it
        return scenario.with_strategy(strategy).prepare().run()


def row(name: str, strategy: str, task: str, log) -> str:
    return (
        f"| {name} | {task} | {strategy} | {log.status} | {log.rms_error() * 1e3:.2f} | "
        f"{np.degrees(log.rms_orientation_error()):.3f} | {int(log.saturated.sum())} | "
        f"{int(log.stopped.sum())} |"
    )


def figure(logs: dict, path: Path) -> None:
    plot = Figure(figsize=(11, 4))
    axes = plot.subplots(1, 2)
    for (name, strategy, task), log in logs.items():
        if task != "pose":
            continue
        label = f"{name}, strategy {1 if strategy == 'cartesian' else 2}"
        style = "--" if strategy == "cartesian" else "-"
        axes[0].semilogy(log.t, np.maximum(np.linalg.norm(log.e, axis=1) * 1e3, 1e-4), style,
                         lw=0.8, label=label)  # fmt: skip
        angle = np.degrees(np.linalg.norm(log.e_orientation, axis=1))
        axes[1].semilogy(log.t, np.maximum(angle, 1e-5), style, lw=0.8, label=label)
    axes[0].set_ylabel("‖p − p_d‖ [mm]")
    axes[1].set_ylabel("‖log₃(R R_dᵀ)‖ [°]")
    axes[0].set_title("Position error, pose task")
    axes[1].set_title("Orientation error, pose task")
    for ax in axes:
        ax.set_xlabel("t [s]")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    plot.tight_layout()
    save_figure(plot, path)


def main() -> None:
    print(environment_line(), flush=True)
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--out", type=Path, default=Path("docs/pose_table.md"))
    parser.add_argument("--figure", type=Path, default=Path("docs/pose_errors.png"))
    args = parser.parse_args()
    lines = [
        "| arm | task | strategy | verdict | RMS position error, last 5 s [mm] | "
        "RMS orientation error, last 5 s [°] | clipped steps | steps at a joint limit |",
        "|---|---|---|---|---|---|---|---|",
    ]
    logs = {}
    for name, strategy, task in RUNS:
        logs[name, strategy, task] = log = run(name, strategy, task, args.duration)
        lines.append(row(name, strategy, task, log))
        print(lines[-1], flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(table_header() + lines) + "\n", encoding="utf-8")
    figure(logs, args.figure)
    print(f"wrote {args.out} and {args.figure}")


if __name__ == "__main__":
    main()
