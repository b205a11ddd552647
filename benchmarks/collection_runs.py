"""What the collection benchmarks (zero_tuning.py, pose_collection.py) share: their options, the
arms they run (every arm of nnac.model.collection and random arms), the runs spread over processes, and
the table written out.
"""

from __future__ import annotations

import argparse
import tempfile
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from environment import table_header

from nnac.model.collection import example_robot_data_arms, random_arms


def arguments(description: str, default_out: str) -> argparse.Namespace:
    """``--random N --first-seed K --duration S --jobs J --out FILE``, parsed."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--random", type=int, default=30, help="random arms (seeds K…)")
    parser.add_argument("--first-seed", type=int, default=0, help="the first random arm's seed")
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path(default_out))
    return parser.parse_args()


def arms(args: argparse.Namespace) -> list:
    """Every arm of example-robot-data, then ``args.random`` random arms written to a fresh folder."""
    folder = Path(tempfile.mkdtemp(prefix="nnac-random-arms-"))
    return example_robot_data_arms() + random_arms(folder, args.random, args.first_seed)


def arm_rows(
    run_arm: Callable[[object, float], list[dict]], entries: list, args: argparse.Namespace
) -> Iterator[list[dict]]:
    """``run_arm(entry, duration)`` on every arm, ``args.jobs`` at a time: each arm's rows, in order."""
    with ProcessPoolExecutor(args.jobs) as pool:
        yield from pool.map(run_arm, entries, [args.duration] * len(entries))


def write_table(path: Path, lines: list[str]) -> None:
    """The markdown lines to ``path`` (its folder made if needed), under the environment line
    (:func:`environment.table_header`), and say so."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(table_header() + lines) + "\n", encoding="utf-8")
    print(f"wrote {path}")
