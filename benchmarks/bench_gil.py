"""What another thread that wants the GIL costs a run: alone, beside a waiting thread, and beside it
with one fancy index put back into every step.

A Dask worker runs a sweep case in a thread while its event loop, in another, wants the GIL a few
dozen times a second. If a step lets go of the GIL (NumPy does around fancy indexing, ``take``,
``dot``, ``norm``, ``argmax``, ``svd``, random draws, and ``np.zeros`` of more than 1 kB), the
waiting thread is woken at each release and loses the GIL again at once, and the step's thread
pays for each of those wake-ups. nnac's steps keep the GIL (``tests/test_gil.py``). This script
times a prepared run of each scenario three ways, alternately, several times, and prints medians:

- alone;
- beside a thread that wants the GIL 50 times a second (as a worker's event loop does);
- beside that thread, with the task rows taken through a fancy index again (one release a step,
  as before :mod:`nnac.model.row_selection`).

    python benchmarks/bench_gil.py [--repeats 5] [--duration 10]
"""

from __future__ import annotations

import argparse
import statistics
import threading
import time
import warnings
from contextlib import nullcontext

import numpy as np
from environment import environment_line

from nnac.model.row_selection import RowSelection
from nnac.setup.scenario_file import scenario_from_table

SCENARIOS = {
    "planar3r, strategy 1": {},
    "planar3r, strategy 2": {"strategy": {"kind": "augmented"}},
    "panda pose, strategy 2": {
        "robot": {"name": "panda", "task": "pose"},
        "strategy": {"kind": "augmented"},
    },
}


class Waiter:
    """A thread that wants the GIL every 20 ms, like a Dask worker's event loop, while in use."""

    def __enter__(self):
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run)
        self._thread.start()
        return self

    def _run(self) -> None:
        while not self._stop.wait(0.02):  # each return asks for the GIL back
            pass

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()


class FancyRows:
    """Within it, the task rows come through a fancy index again: one GIL release per step."""

    def __enter__(self):
        self._take = RowSelection.take
        take = self._take

        def fancy(selection, array, axis=0):
            rows = take(selection, array, axis)
            return rows[np.arange(rows.shape[0])]

        RowSelection.take = fancy
        return self

    def __exit__(self, *exc):
        RowSelection.take = self._take


def timed_run(table: dict, waiter: bool, fancy: bool) -> float:
    """Wall time [s] of one prepared run of ``table`` (preparation not included)."""
    prepared = scenario_from_table(table).prepare()
    with Waiter() if waiter else nullcontext(), FancyRows() if fancy else nullcontext():
        start = time.perf_counter()
        prepared.run()
        return time.perf_counter() - start


def main() -> None:
    print(environment_line(), flush=True)
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--duration", type=float, default=10.0, help="simulated seconds per run")
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    ways = {"alone": (False, False), "waiter": (True, False), "waiter + fancy": (True, True)}
    print(
        f"{'scenario':24s} {'alone':>8s} {'waiter':>8s} {'ratio':>6s} {'+fancy':>8s} {'ratio':>6s}"
    )
    for name, table in SCENARIOS.items():
        table = {**table, "simulation": {"duration": args.duration}}
        timed_run(table, False, False)  # compiled code loaded, caches warm
        times = {way: [] for way in ways}
        for _ in range(args.repeats):
            for way, (waiter, fancy) in ways.items():
                times[way].append(timed_run(table, waiter, fancy))
        alone, waiting, fancy = (statistics.median(times[way]) for way in ways)
        print(f"{name:24s} {alone:7.2f}s {waiting:7.2f}s {waiting / alone:6.2f} "
              f"{fancy:7.2f}s {fancy / alone:6.2f}")  # fmt: skip


if __name__ == "__main__":
    main()
