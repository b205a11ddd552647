"""Sweep throughput: the 64-case example sweep on the local Dask cluster against the same cases one
after another in this process.

    python benchmarks/bench_sweep.py [--spec examples/sweep_seeds.toml] [--workers N] [--repeat 3]

Both sides start cold in the same way: the sequential side runs :func:`nnac.sweep_case.run_case` in
a fresh process per repeat (robot load and the compiled kernel's cache included, once), the cluster
side includes starting and closing the LocalCluster. The two sides alternate ``--repeat`` times;
prints each repeat and the medians' cases per second and ratio, and checks that both gave the same
RMS error on every case.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from nnac.sweep import run_sweep
from nnac.sweep_spec import load_spec

SEQUENTIAL = """
import json, sys, time
from nnac.sweep_case import run_case
from nnac.sweep_spec import load_spec
spec = load_spec(sys.argv[1])
start = time.perf_counter()
rms = {case.key: run_case(case.table).get("rms_error_last_5s_m") for case in spec.cases}
print(json.dumps({"seconds": time.perf_counter() - start, "rms": rms}))
"""


def sequential(spec_path: Path) -> tuple[float, dict]:
    """Seconds for every case one after another (a fresh process), and each case's RMS."""
    import json

    start = time.perf_counter()
    output = subprocess.run([sys.executable, "-c", SEQUENTIAL, str(spec_path)], check=True,
                            capture_output=True, text=True).stdout  # fmt: skip
    elapsed = time.perf_counter() - start  # the process's start and imports included
    return elapsed, json.loads(output.splitlines()[-1])["rms"]


def cluster(spec_path: Path, workers: int | None) -> tuple[float, dict]:
    """Seconds for the whole sweep on a fresh local cluster, and each case's RMS."""
    spec = load_spec(spec_path)
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        result = run_sweep(spec, folder, workers=workers, progress=False)
        elapsed = time.perf_counter() - start
    return elapsed, {row["case_key"]: row.get("rms_error_last_5s_m") for row in result.rows}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spec", type=Path, default=Path("examples/sweep_seeds.toml"))
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    cases = len(load_spec(args.spec).cases)
    ones, manys, same = [], [], True
    for repeat in range(args.repeat):
        one, rms_one = sequential(args.spec)
        many, rms_many = cluster(args.spec, args.workers)
        same &= all(rms_one[key] == rms_many[key] for key in rms_one)
        ones.append(one)
        manys.append(many)
        print(f"repeat {repeat}: one after another {one:.1f} s, local cluster {many:.1f} s "
              f"({one / many:.2f}x)", flush=True)  # fmt: skip
    one, many = statistics.median(ones), statistics.median(manys)
    print(f"{cases} cases, medians of {args.repeat}: one after another {one:.1f} s "
          f"({cases / one:.2f} cases/s); local cluster {many:.1f} s ({cases / many:.2f} cases/s); "
          f"throughput ratio {one / many:.2f}x; the same RMS on every case: {same}")  # fmt: skip


if __name__ == "__main__":
    main()
