"""What a live Meshcat view costs the 20 s default run, at the viewer's fastest speed factor.

    python benchmarks/bench_viewer.py [--repeats 5]

Times ``scenario.run()`` with no viewer and with a viewer attached at speed = inf (it never waits, so
the difference is the cost of sending ~30 frames per simulated second), alternately in one process,
and prints the medians and their ratio. No browser needs to be connected: the Meshcat server does the
same work either way.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

from environment import environment_line

from nnac.setup.scenario import default_scenario
from nnac.viewer.meshcat_viewer import Viewer


def main() -> None:
    print(environment_line(), flush=True)
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    scenario = default_scenario()
    robot = scenario.robot()
    scenario.run()  # load the compiled kernel
    bare, viewed = [], []
    with Viewer(robot) as viewer:
        for _ in range(args.repeats):
            start = time.perf_counter()
            scenario.run()
            bare.append(time.perf_counter() - start)
            viewer.clear_trace()
            start = time.perf_counter()
            scenario.run(observer=viewer.observer(math.inf))
            viewed.append(time.perf_counter() - start)
    ratio = statistics.median(v / b for b, v in zip(bare, viewed))
    print(f"20 s default run, {args.repeats} runs each, medians:")
    print(f"  no viewer:               {statistics.median(bare):.3f} s wall")
    print(f"  viewer at speed = inf:   {statistics.median(viewed):.3f} s wall")
    print(f"  ratio: {ratio:.2f}x (median of per-run ratios)")


if __name__ == "__main__":
    main()
