"""How long examples/quickstart.ipynb takes to execute, as its test executes it (nbclient).

    python benchmarks/bench_notebook.py [--repeats 1]

Executes the notebook in its own folder with the ``python3`` kernel (a fresh kernel each time: its
start, nnac's imports, the three runs and their views) and prints the median wall time.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import nbclient
import nbformat
from environment import environment_line

NOTEBOOK = Path(__file__).resolve().parent.parent / "examples" / "quickstart.ipynb"


def main() -> None:
    print(environment_line(), flush=True)
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=1)
    args = parser.parse_args()
    walls = []
    for _ in range(args.repeats):
        notebook = nbformat.read(NOTEBOOK, as_version=4)
        client = nbclient.NotebookClient(notebook, timeout=120, kernel_name="python3",
                                         resources={"metadata": {"path": str(NOTEBOOK.parent)}})  # fmt: skip
        start = time.perf_counter()
        client.execute()
        walls.append(time.perf_counter() - start)
    print(f"examples/quickstart.ipynb executed in {statistics.median(walls):.1f} s wall "
          f"(median of {args.repeats})")  # fmt: skip


if __name__ == "__main__":
    main()
