"""What each redundancy criterion costs strategy 2's closed loop, against the rest posture's.

The Panda preset's scenario with strategy 2, the same run once per criterion: the built-in rest
posture (the reference), joint limits, manipulability, clearance (with obstacles the run comes
near, so that its barrier is active for part of the run) and a user's gradient-only criterion from
a file (``examples/soft_rest.py``, no Hessian: differenced along the null space). Each run is
prepared once (not timed) and run ``--repeats`` times in turn with the others; the script prints
the median wall time per step and the median of the per-round ratios to the rest posture's step,
and for clearance the share of steps in which a pair was within its safety distance.

    python benchmarks/bench_criteria.py [--repeats 7] [--duration 2]

The runs are 2 s by default: under ``joint_limits`` alone the Panda preset's joint 6 reaches its
lower limit at t = 2.34 s, where that barrier is infinite, and the run diverges; the cost per step
does not depend on the run's length. The RMS column is over the whole run where it is shorter
than 5 s.
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
from environment import environment_line

from nnac.model.obstacles import obstacle_from_text
from nnac.setup.presets import scenario_for

ROOT = Path(__file__).resolve().parent.parent
#: Label → (criterion entry, obstacles as --obstacle texts).
ROWS = {
    "rest posture (reference)": ("rest_posture", ()),
    "joint limits": ("joint_limits", ()),
    "manipulability": ("manipulability", ()),
    "rest posture + clearance": ("rest_posture+clearance", ("sphere:-0.244,0.152,0.534,0.05",)),
    "user's gradient-only (soft_rest.py)": (f"{ROOT / 'examples' / 'soft_rest.py'}:SoftRest", ()),
}


def prepared_runs(duration: float) -> dict:
    """Each row's prepared run of the Panda preset, strategy 2."""
    base = replace(scenario_for("panda"), duration=duration)
    runs = {}
    for label, (criterion, obstacles) in ROWS.items():
        scenario = replace(
            base.with_strategy("augmented", criterion=criterion),
            obstacles=tuple(obstacle_from_text(t, i + 1) for i, t in enumerate(obstacles)),
        )
        runs[label] = scenario.prepare()
    return runs


def main() -> None:
    print(environment_line(), flush=True)
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--duration", type=float, default=2.0, help="simulated seconds per run")
    args = parser.parse_args()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        runs = prepared_runs(args.duration)
        times = {label: [] for label in runs}
        logs = {}
        for _ in range(args.repeats):
            for label, prepared in runs.items():
                start = time.perf_counter()
                logs[label] = prepared.run()
                times[label].append(time.perf_counter() - start)
    steps = round(args.duration / runs[next(iter(runs))].scenario.period)
    reference = times[next(iter(times))]
    print(f"Panda preset, strategy 2, {args.duration:g} s runs ({steps} steps), "
          f"{args.repeats} rounds, medians:")  # fmt: skip
    print(
        "| criterion | closed loop [us/step] | / rest posture | status | RMS, last 5 s or all [mm] |"
    )
    print("|---|---|---|---|---|")
    for label, wall in times.items():
        ratio = statistics.median(w / r for w, r in zip(wall, reference, strict=True))
        log = logs[label]
        summary = log.summary()
        print(f"| {label} | {statistics.median(wall) / steps * 1e6:.1f} | {ratio:.2f}x | "
              f"{summary['status']} | {summary['rms_error_last_5s_m'] * 1e3:.2f} |")  # fmt: skip
    clearance = logs.get("rest posture + clearance")
    if clearance is not None and getattr(clearance, "clearance", None) is not None:
        print(f"clearance run: minimum clearance {np.min(clearance.clearance) * 1e3:.1f} mm")


if __name__ == "__main__":
    main()
