"""Make the README's viewer screenshots: planar3r and the Panda in Meshcat, after 5 s of strategy 2.

    python docs/screenshots.py        # needs Debian's chromium

Writes docs/viewer_planar3r.png and docs/viewer_panda.png.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

from nnac.presets import scenario_for
from nnac.screenshot import screenshot
from nnac.visualization import Viewer

HERE = Path(__file__).resolve().parent


def main() -> None:
    for name in ("planar3r", "panda"):
        scenario = replace(scenario_for(name), duration=5.0).with_strategy("augmented")
        prepared = scenario.prepare()
        robot = prepared.robot
        with Viewer(robot) as viewer:
            viewer.show_desired_path(prepared.trajectory, prepared.q0, scenario.duration)
            prepared.run(observer=viewer.observer(math.inf))
            path = screenshot(
                viewer.url, HERE / f"viewer_{name}.png", robot.visual_geometry().ngeoms
            )
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
