"""The reference of derived start postures, paths and gains that CI compares the code against.

    python benchmarks/derived_reference.py [--out tests/data/derived_reference.json]

Zero tuning means an arm's start posture, path and gains come from its URDF and the code alone, so
the same install anywhere must derive the same ones. This writes them for a fixed set of arms
(:data:`ARMS` of nnac.model.collection and random arms of :data:`RANDOM_SEEDS`), as ``nnac run --urdf F
--tool T --axes A`` prepares them (the default strategy), with the environment line;
``tests/test_derived_reference.py`` derives them again and compares within tolerance. Regenerate it
only on purpose, for a change that is meant to move them, and say so in the commit.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import warnings
from pathlib import Path

import numpy as np
from environment import environment_line

from nnac.exceptions import NnacError
from nnac.model.collection import example_robot_data_arms, random_arms
from nnac.setup.overrides import apply_overrides
from nnac.setup.presets import scenario_for

#: Arms of example-robot-data in the reference: 5 to 10 joints, with and without a rest posture of
#: the self-motion, and the two whose posture round-off once moved (icub_left_arm, a1_leg).
ARMS = ("ur5", "panda", "kinova", "so101", "icub_left_arm", "a1_leg", "tiago_arm", "finger_edu",
        "double_pendulum")  # fmt: skip
RANDOM_SEEDS = tuple(range(6))
DEFAULT_OUT = Path(__file__).resolve().parent.parent / "tests" / "data" / "derived_reference.json"


def trial_arms(folder: Path) -> list:
    """The reference's arms (:class:`nnac.model.collection.ArmEntry`), random ones written to ``folder``."""
    chosen = [entry for entry in example_robot_data_arms() if entry.name in ARMS]
    return chosen + random_arms(folder, len(RANDOM_SEEDS), RANDOM_SEEDS[0])


def derive(entry) -> dict:
    """What nnac derives for one arm before any simulation: the strategy, the start posture q0
    [rad], the path's radius [m], and the gains (K_v [N·s/m], Λ [1/s], the output Γ of Ĥ* per
    row, and for strategy 2 the h rows' K_v, Λ and scale); or the refusal's text."""
    scenario = apply_overrides(
        scenario_for(str(entry.urdf)), {"robot": {"tool": entry.tool, "axes": entry.axes}}
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            prepared = scenario.prepare()
        except NnacError as error:
            return {"refused": str(error)}
    gains = prepared.controller.gains
    rows = prepared.task.dimension
    derived = {
        "strategy": prepared.scenario.strategy_choice(prepared.robot)[0],
        "q0": prepared.q0.tolist(),
        "radius": float(getattr(prepared.trajectory, "radius", float("nan"))),
        "kv": np.broadcast_to(gains.kv, (prepared.robot.m,)).tolist(),
        "lam": np.broadcast_to(gains.lam, (prepared.robot.m,)).tolist(),
        "gamma_h": (gains.gamma_h_output * gains.row_factors(rows)).tolist(),
    }
    if derived["strategy"] == "augmented":
        h_rows = rows - prepared.robot.m
        derived["h_kv"] = np.broadcast_to(gains.h_kv, (h_rows,)).tolist()
        derived["h_lam"] = np.broadcast_to(gains.h_lam, (h_rows,)).tolist()
        derived["h_scale"] = float(prepared.task.scale)
    return derived


def main() -> None:
    print(environment_line(), flush=True)
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args()
    reference = {"environment": environment_line(), "arms": {}}
    for entry in trial_arms(Path(tempfile.mkdtemp(prefix="nnac-reference-arms-"))):
        reference["arms"][entry.name] = derive(entry)
        print(entry.name, json.dumps(reference["arms"][entry.name])[:150], flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(reference, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
