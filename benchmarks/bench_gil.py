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

Beside each time with the thread, on Linux, the thread's wake-ups per control step (its per-thread
context switches): ~0.01 when the steps keep the GIL (the thread's own 50 a second), about one
with a release a step. This figure depends on the run's wall time, hence on the machine's load
(0.12 where 0.01 was expected, on a loaded 2-core machine); ``tests/test_gil.py`` counts releases
in a form that does not.

    python benchmarks/bench_gil.py [--repeats 5] [--duration 10]
"""

from __future__ import annotations

import argparse
import statistics
import sys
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
        self._stop, self._started = threading.Event(), threading.Event()
        self._thread = threading.Thread(target=self._run)
        self._thread.start()
        self._started.wait()
        self._before = self.switches()
        return self

    def _run(self) -> None:
        self.native_id = threading.get_native_id()
        self._started.set()
        while not self._stop.wait(0.02):  # each return asks for the GIL back
            pass

    def switches(self) -> int | None:
        """The thread's voluntary context switches so far (Linux), else None."""
        if not sys.platform.startswith("linux"):
            return None
        with open(f"/proc/self/task/{self.native_id}/status") as status:
            for line in status:
                if line.startswith("voluntary_ctxt_switches"):
                    return int(line.split()[1])
        return None

    def wakeups(self) -> int | None:
        """Its wake-ups since it started (Linux), else None."""
        after = self.switches()
        return None if after is None or self._before is None else after - self._before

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


def timed_run(table: dict, waiter: bool, fancy: bool) -> tuple[float, float | None]:
    """Wall time [s] of one prepared run of ``table`` (preparation not included), and the waiter's
    wake-ups per control step (None without a waiter, or off Linux)."""
    prepared = scenario_from_table(table).prepare()
    with Waiter() if waiter else nullcontext() as thread, FancyRows() if fancy else nullcontext():
        start = time.perf_counter()
        log = prepared.run()
        seconds = time.perf_counter() - start
        wakeups = thread.wakeups() if thread is not None else None
    return seconds, None if wakeups is None else wakeups / len(log.t)


def _per_step(values: list) -> str:
    known = [v for v in values if v is not None]
    return f"{statistics.median(known):9.3f}" if known else f"{'-':>9s}"


def main() -> None:
    print(environment_line(), flush=True)
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--duration", type=float, default=10.0, help="simulated seconds per run")
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    ways = {"alone": (False, False), "waiter": (True, False), "waiter + fancy": (True, True)}
    print(f"{'scenario':24s} {'alone':>8s} {'waiter':>8s} {'ratio':>6s} {'wake/step':>9s} "
          f"{'+fancy':>8s} {'ratio':>6s} {'wake/step':>9s}")  # fmt: skip
    for name, table in SCENARIOS.items():
        table = {**table, "simulation": {"duration": args.duration}}
        timed_run(table, False, False)  # compiled code loaded, caches warm
        times = {way: [] for way in ways}
        wakeups = {way: [] for way in ways}
        for _ in range(args.repeats):
            for way, (waiter, fancy) in ways.items():
                seconds, per_step = timed_run(table, waiter, fancy)
                times[way].append(seconds)
                wakeups[way].append(per_step)
        alone, waiting, fancy = (statistics.median(times[way]) for way in ways)
        print(f"{name:24s} {alone:7.2f}s {waiting:7.2f}s {waiting / alone:6.2f} "
              f"{_per_step(wakeups['waiter'])} {fancy:7.2f}s {fancy / alone:6.2f} "
              f"{_per_step(wakeups['waiter + fancy'])}")  # fmt: skip


if __name__ == "__main__":
    main()
