"""robosuite's plant mismatch against the controllers' nominal model: the mismatch table of
docs/mujoco.md (docs/mismatch_table.md).

    python benchmarks/mismatch_table.py [--robots panda ur5 xarm7] [--duration 20] [--out docs/mismatch_table.md]

robosuite gives its MuJoCo arms armature 5/(i+1) on joint i = 0…n−1, damping 0.1 and frictionloss
0.1 (``--armature 5,2.5,… --joint-damping 0.1 --joint-friction 0.1 --plant mujoco``). Each arm's
default scenario (derived gains) runs on MuJoCo without and with that mismatch, under the neural
controller (strategies 1 and 2) and the two model-based baselines of ``nnac compare``, OSC and PD +
gravity, whose model is the nominal URDF's (what the designer has): the neural controller's gains
are derived from that same nominal URDF, and nothing is retuned for the mismatch. For each: status,
RMS tool error over the last 5 s, peak error, and how much the mismatch multiplies the RMS.
"""

from __future__ import annotations

import argparse
import warnings
from pathlib import Path

import numpy as np
from environment import environment_line, table_header

from nnac.app.compare import entries, run_entry
from nnac.exceptions import NnacError
from nnac.setup.overrides import apply_overrides
from nnac.setup.presets import scenario_for

#: The controllers of the table, by their name in ``nnac compare``.
CONTROLLERS = ("neural, strategy 1 (paper)", "neural, strategy 2 (paper)", "PD + exact gravity",
               "OSC, exact model")  # fmt: skip
LABELS = {"PD + exact gravity": "PD + gravity (nominal model)",
          "OSC, exact model": "OSC (nominal model)"}  # fmt: skip


def robosuite_mismatch(n: int) -> dict:
    """robosuite's defaults as ``[plant]`` entries for an arm of n joints."""
    return {"engine": "mujoco", "armature": [5.0 / (i + 1) for i in range(n)],
            "joint_damping": 0.1, "joint_friction": 0.1}  # fmt: skip


def measure(entry, scenario) -> dict:
    """One controller on one plant: status, RMS over the last 5 s and peak error [mm]."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            log = run_entry(entry, scenario, disturbance=False)[0]
        except NnacError as error:
            return {"status": type(error).__name__, "rms": np.nan, "peak": np.nan}
    error = np.linalg.norm(log.e, axis=1)
    return {"status": log.status, "rms": log.rms_error(5.0) * 1e3, "peak": error.max() * 1e3}


def rows(robot_name: str, duration: float) -> list[str]:
    """The table rows of one arm."""
    base = apply_overrides(scenario_for(robot_name), {"simulation": {"duration": duration}})
    n = base.robot().n
    nominal = apply_overrides(base, {"plant": {"engine": "mujoco"}})
    mismatched = apply_overrides(base, {"plant": robosuite_mismatch(n)})
    lines = []
    for entry in entries():
        if entry.name not in CONTROLLERS:
            continue
        if entry.strategy == "augmented" and n <= base.robot().m:
            continue
        clean, off = measure(entry, nominal), measure(entry, mismatched)
        factor = off["rms"] / clean["rms"]
        lines.append(
            f"| {robot_name} | {LABELS.get(entry.name, entry.name)} | {clean['status']} | "
            f"{clean['rms']:.3g} | {off['status']} | {off['rms']:.3g} | {off['peak']:.3g} | "
            f"{factor:.2f} |"
        )
        print(lines[-1], flush=True)
    return lines


def main() -> None:
    print(environment_line(), flush=True)
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", nargs="+", default=["panda", "ur5", "xarm7"])
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--out", type=Path, default=Path("docs/mismatch_table.md"))
    args = parser.parse_args()
    lines = [
        f"MuJoCo plant, {args.duration:g} s at 1 ms; mismatch = robosuite's armature 5/(i+1), "
        "damping 0.1, frictionloss 0.1; the controllers' model and gains are the nominal URDF's.",
        "",
        "| arm | controller | nominal | RMS nominal [mm] | mismatch | RMS mismatch [mm] | "
        "peak mismatch [mm] | RMS × |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name in args.robots:
        lines += rows(name, args.duration)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(table_header() + lines) + "\n", encoding="utf-8")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
