"""What `nnac replay LOG --export-html page.html` of a 20 s run costs: wall time and page size.

    python benchmarks/bench_export.py [--repeats 3] [--old /path/to/older/nnac]

For the planar default arm and the Panda (each its preset's 20 s run, simulated once into a
temporary folder), times the whole command as a user types it (a fresh process: imports, the robot's
load, the page) and prints the median wall time and the page's size. ``--old`` names the ``nnac``
command of an older checkout (run with no PYTHONPATH, so it imports its own code): its export is
timed too, once at its default speed and once with ``--speed inf``, and the ratios printed.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from environment import environment_line

from nnac.model.reach import reach
from nnac.model.robot import Robot
from nnac.viewer.compact_mesh import CELL_SHARE, bvh_arrays, compact_mesh

ROOT = Path(__file__).resolve().parent.parent
#: This checkout's command line, whatever `nnac` the PATH holds.
THIS = [sys.executable, "-c", "import sys; from nnac.app.cli import main; sys.exit(main())"]


def timed(command: list[str], env: dict) -> float:
    """The wall time [s] of one run of ``command``, which must succeed."""
    start = time.perf_counter()
    subprocess.run(command, env=env, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - start


def mesh_vertices(name: str) -> tuple[int, int]:
    """The vertices of the arm's URDF meshes, and of the page's compacted meshes."""
    robot = Robot.load(name)
    cell = CELL_SHARE * reach(robot)[1]
    before = after = 0
    for item in robot.visual_geometry().geometryObjects:
        if hasattr(item.geometry, "num_tris") and item.geometry.num_tris:
            vertices, faces = bvh_arrays(item.geometry)
            before += len(vertices)
            after += len(compact_mesh(vertices, faces, cell)[0])
    return before, after


def main() -> None:
    print(environment_line(), flush=True)
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--old", help="an older checkout's nnac command, to compare with")
    args = parser.parse_args()
    here = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "agg"}
    old_env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    with tempfile.TemporaryDirectory(prefix="nnac-bench-export-") as folder:
        folder = Path(folder)
        for robot in ("planar3r", "panda"):
            out = folder / robot
            subprocess.run([*THIS, "run", "--robot", robot, "--no-figures", "--quiet", "--out",
                            str(out)], env=here, check=True, stdout=subprocess.DEVNULL)  # fmt: skip
            log, page = str(out / "log.npz"), folder / f"{robot}.html"
            new = [timed([*THIS, "replay", log, "--export-html", str(page)], here)
                   for _ in range(args.repeats)]  # fmt: skip
            size = page.stat().st_size
            print(f"{robot}, 20 s run: this checkout {statistics.median(new):.2f} s wall "
                  f"(median of {args.repeats}), page {size / 1e6:.2f} MB", flush=True)  # fmt: skip
            before, after = mesh_vertices(robot)
            if before:
                print(f"  meshes: {before} vertices, {after} in the page", flush=True)
            if not args.old:
                continue
            for speed in ([], ["--speed", "inf"]):
                old_page = folder / f"{robot}-old.html"
                wall = timed([args.old, "replay", log, *speed, "--export-html", str(old_page)],
                             old_env)  # fmt: skip
                old_size = old_page.stat().st_size
                label = " ".join(speed) or "default speed"
                print(f"  old ({label}): {wall:.2f} s wall, page {old_size / 1e6:.2f} MB; "
                      f"ratios {wall / statistics.median(new):.1f}x time, "
                      f"{old_size / size:.1f}x size", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
