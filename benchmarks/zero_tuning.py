"""Arms nobody tuned: every arm of nnac.model.collection and random arms, the default strategy, nothing but the URDF.

    python benchmarks/zero_tuning.py [--random 30] [--first-seed 0] [--duration 20]
                                     [--out docs/zero_tuning.md]

Each arm runs as ``nnac run --urdf FILE --tool FRAME --axes AXES`` runs it: the strategy (auto:
strategy 2 where the arm is redundant for its task, else 1), the start posture, the path, the
integrator and the gains are nnac's own choice. A redundant arm also runs strategy 1
(``--strategy cartesian``), the paper's τ = Jᵀu, as the reference its Ω is compared with; that row
is listed, and counted apart. For each run: the RMS tool
error over the last 5 s, the share of steps whose torque the effort limits clipped, the mean of the
strategy-2 criterion Ω along the run (the rest posture at the start with its guard at the joint
limits, evaluated on strategy 1's joints too), and the chosen bandwidth, K_v and Γ_H. A run passes
when it completes with an RMS error of at most 10 mm (5 mm for an arm whose reach is under
0.5 m), fewer than 1 % of its steps clipped, fewer than 1 % with a joint held at a position limit by
the plant's stops, and, for strategy 2, a mean Ω below strategy 1's. Runs nnac refuses before
simulating are listed with the reason. Writes the markdown table and prints each row as it comes.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import replace

import numpy as np
from collection_runs import arguments, arm_rows, arms, write_table
from environment import environment_line

from nnac.exceptions import NnacError, SimulationDivergedError
from nnac.setup.overrides import apply_overrides
from nnac.setup.presets import scenario_for


def run_arm(entry, duration: float) -> list[dict]:
    """The default strategy of one arm, then strategy 1 where that was strategy 2; one dict per
    run (``default`` says which is the default's)."""
    base = apply_overrides(
        scenario_for(str(entry.urdf)), {"robot": {"tool": entry.tool, "axes": entry.axes}}
    )
    base = replace(base, duration=duration)
    rows = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            robot = base.robot()
        except NnacError as error:
            return [{"arm": entry.name, "strategy": "—", "refused": str(error)}]
        default = base.strategy_choice(robot)[0]
        kinds = [default] + (["cartesian"] if default == "augmented" else [])
        criterion = None
        for kind in kinds:
            row = {"arm": entry.name, "strategy": kind, "n": robot.n, "default": kind == default}
            try:
                prepared = (base if kind == default else base.with_strategy(kind)).prepare()
            except NnacError as error:
                rows.append({**row, "refused": str(error)})
                continue
            if kind == "augmented":
                criterion = prepared.task.criterion
            start = time.perf_counter()
            try:
                log = prepared.run()
                status = log.status  # complete, or degraded (the run's own verdict)
            except SimulationDivergedError as error:
                log, status = error.log, "diverged"
            gains = prepared.controller.gains
            rows.append({
                **row, "status": status, "log": log, "reach": prepared.start.reach,
                "radius": getattr(prepared.trajectory, "radius", float("nan")),
                "rms_mm": log.rms_error(5.0) * 1e3, "clipped": 100 * log.saturated.mean(),
                "stopped": 100 * log.stopped.mean(),
                "omega": prepared.tuning.report["bandwidth_rad_s"],
                "kv": (min(gains.kv), max(gains.kv)),
                "gamma_h": gains.gamma_h_output * gains.row_factors(prepared.task.dimension),
                "wall": time.perf_counter() - start,
            })  # fmt: skip
    for row in rows:
        log = row.pop("log", None)
        if log is not None and criterion is not None:
            row["omega_mean"] = float(np.mean([criterion.value(q) for q in log.q]))
    return rows


def verdict(row: dict, rows: list[dict]) -> str:
    """'pass', or what failed."""
    if "refused" in row:
        return "refused"
    tolerance = 5.0 if row["reach"] < 0.5 else 10.0
    problems = []
    if row["status"] not in ("complete", "degraded"):  # degraded: the reasons below say why
        problems.append(row["status"])
    if row["rms_mm"] > tolerance:
        problems.append(f"RMS > {tolerance:g} mm")
    if row["clipped"] >= 1.0:
        problems.append("≥ 1 % clipped")
    if row["stopped"] >= 1.0:
        problems.append("≥ 1 % at a joint limit")
    if row["strategy"] == "augmented":
        first = next((r for r in rows if r["strategy"] == "cartesian" and "omega_mean" in r), None)
        if first is not None and not row["omega_mean"] < first["omega_mean"]:
            problems.append("Ω not below strategy 1's")
    return ", ".join(problems) or "pass"


def markdown(row: dict, rows: list[dict]) -> str:
    strategy = row["strategy"] + (" (default)" if row.get("default") else " (reference)")
    if "refused" in row:
        return f"| {row['arm']} | {strategy} | refused: {row['refused'][:160]} ||||||||"
    omega = f"{row['omega_mean']:.3g}" if "omega_mean" in row else "—"
    gamma = row["gamma_h"]
    return (
        f"| {row['arm']} | {strategy} | {row['n']} | {row['reach']:.2f} | "
        f"{row['radius']:.3f} | {row['rms_mm']:.2f} | {row['clipped']:.1f} | "
        f"{row['stopped']:.1f} | {omega} | "
        f"{row['omega']:.3g} | {row['kv'][0]:.3g}–{row['kv'][1]:.3g} | "
        f"{gamma.min():.3g}–{gamma.max():.3g} | {verdict(row, rows)} |"
    )


def main() -> None:
    print(environment_line(), flush=True)
    args = arguments(__doc__.splitlines()[0], "docs/zero_tuning.md")
    entries = arms(args)
    lines = [
        "| arm | strategy | n | reach [m] | radius [m] | RMS, last 5 s [mm] | clipped [%] | "
        "at a joint limit [%] | "
        "mean Ω | ω [rad/s] | K_v [N·s/m] | Γ_H | result |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    counts = {key: 0 for key in ("pass", "refused", "total", "reference", "reference_pass")}
    failing = []
    for rows in arm_rows(run_arm, entries, args):
        for row in rows:
            lines.append(markdown(row, rows))
            result = verdict(row, rows)
            if row.get("default", True):
                counts["total"] += 1
                counts["pass"] += result == "pass"
                counts["refused"] += result == "refused"
                if result != "pass":
                    failing.append(row["arm"])
            else:
                counts["reference"] += 1
                counts["reference_pass"] += result == "pass"
            print(lines[-1], flush=True)
    summary = (
        f"With the default strategy {counts['pass']} of {counts['total']} arms pass, "
        f"{counts['refused']} refused before simulating ({len(entries)} arms: "
        f"{len(entries) - args.random} of example-robot-data, {args.random} random from seed "
        f"{args.first_seed}; {args.duration:g} s each); strategy 1, the reference on the "
        f"{counts['reference']} redundant arms, passes {counts['reference_pass']}."
        + (f" Not passing: {', '.join(failing)}." if failing else "")
    )
    lines += ["", summary]
    print(lines[-1])
    write_table(args.out, lines)


if __name__ == "__main__":
    main()
