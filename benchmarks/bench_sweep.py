"""Sweep throughput: the 64-case example sweep on the local Dask cluster against the same cases one
after another in one process, and what the machine itself allows.

    python benchmarks/bench_sweep.py [--spec examples/sweep_seeds.toml] [--workers N] [--repeat 3]

Three ways of running the same cases, each started cold, are timed ``--repeat`` times:

- one after another: :func:`nnac.sweep.case.run_case` on every case in a fresh process (its
  start, imports, robot load and compiled functions' cache included, once);
- local cluster: :func:`nnac.sweep.run.run_sweep` on a fresh LocalCluster (starting and closing it, and
  writing results.csv, summary.md and the figure, included);
- plain processes: the cases dealt out to as many fresh processes as the cluster has workers,
  started together, no Dask: what the machine's cores give at that time with nothing of Dask's in
  the way (a fixed share each, where the cluster hands out the next case to whichever is free).

The order of the three turns each repeat, so that a machine growing slower or faster over the run
does not favour one of them. Prints each repeat, the medians' cases per second and ratios, the
median of the repeats' own ratios, and checks that every way gave the same RMS error on every case.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from environment import environment_line

from nnac.sweep.run import run_sweep
from nnac.sweep.spec import load_spec

#: One process running the ``part``-th of ``share`` consecutive runs of the SPEC's cases, one after
#: another (consecutive: a grid's last key varies fastest, so each part gets every value of it).
SEQUENTIAL = """
import json, sys
from nnac.sweep.case import run_case
from nnac.sweep.spec import load_spec
spec, part, share = load_spec(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
size = -(-len(spec.cases) // share)
cases = spec.cases[part * size : (part + 1) * size]
print(json.dumps({case.key: run_case(case.table).get("rms_error_last_5s_m") for case in cases}))
"""


def processes(spec_path: Path, count: int) -> tuple[float, dict]:
    """Seconds for every case dealt out to ``count`` fresh processes started together, and each
    case's RMS (the processes' start and imports included)."""
    start = time.perf_counter()
    running = [subprocess.Popen([sys.executable, "-c", SEQUENTIAL, str(spec_path), str(part),
                                 str(count)], stdout=subprocess.PIPE, text=True)
               for part in range(count)]  # fmt: skip
    outputs = [process.communicate()[0] for process in running]
    elapsed = time.perf_counter() - start
    if any(process.returncode for process in running):
        sys.exit("bench_sweep: a process running cases failed")
    rms = {}
    for output in outputs:
        rms.update(json.loads(output.splitlines()[-1]))
    return elapsed, rms


def cluster(spec_path: Path, workers: int | None) -> tuple[float, dict]:
    """Seconds for the whole sweep on a fresh local cluster, and each case's RMS."""
    spec = load_spec(spec_path)
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        result = run_sweep(spec, folder, workers=workers, progress=False)
        elapsed = time.perf_counter() - start
    return elapsed, {row["case_key"]: row.get("rms_error_last_5s_m") for row in result.rows}


def main() -> None:
    print(environment_line(), flush=True)
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spec", type=Path, default=Path("examples/sweep_seeds.toml"))
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    cases = len(load_spec(args.spec).cases)
    workers = args.workers or os.cpu_count() or 1
    ways = {
        "one after another": lambda: processes(args.spec, 1),
        "local cluster": lambda: cluster(args.spec, workers),
        f"{workers} plain processes": lambda: processes(args.spec, workers),
    }
    names = list(ways)
    seconds: dict[str, list[float]] = {name: [] for name in names}
    same = True
    for repeat in range(args.repeat):
        order = names[repeat % len(names) :] + names[: repeat % len(names)]
        rms = {}
        for name in order:
            elapsed, rms[name] = ways[name]()
            seconds[name].append(elapsed)
        same &= all(rms[name] == rms[names[0]] for name in names)
        one = seconds[names[0]][-1]
        print(f"repeat {repeat}: " + ", ".join(
            f"{name} {seconds[name][-1]:.1f} s ({one / seconds[name][-1]:.2f}x)" for name in names
        ), flush=True)  # fmt: skip
    medians = {name: statistics.median(seconds[name]) for name in names}
    one = medians[names[0]]
    print(f"{cases} cases, medians of {args.repeat}: " + "; ".join(
        f"{name} {medians[name]:.1f} s ({cases / medians[name]:.2f} cases/s, {one / medians[name]:.2f}x)"
        for name in names
    ) + f"; the same RMS on every case: {same}")  # fmt: skip
    # The machine's speed drifts between repeats; a repeat's three ways ran back to back, so the
    # ratio within each repeat leaves the drift out, where the ratio of the medians may not.
    paired = {name: statistics.median(a / b for a, b in zip(seconds[names[0]], seconds[name]))
              for name in names[1:]}  # fmt: skip
    print("median of the repeats' own ratios: " + "; ".join(
        f"{name} {ratio:.2f}x" for name, ratio in paired.items()))  # fmt: skip


if __name__ == "__main__":
    main()
