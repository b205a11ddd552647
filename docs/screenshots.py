"""Make the README's viewer screenshots: planar3r and the Panda in Meshcat, after 5 s of strategy 2,
and the Panda on a pose task (its tool and desired frames drawn).

    python docs/screenshots.py        # needs Debian's chromium

Writes docs/viewer_planar3r.png, docs/viewer_panda.png and docs/viewer_panda_pose.png.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

from nnac.setup.presets import scenario_for
from nnac.viewer.meshcat_viewer import Viewer
from nnac.viewer.screenshot import screenshot

HERE = Path(__file__).resolve().parent


def main() -> None:
    for name, task in (("planar3r", "position"), ("panda", "position"), ("panda", "pose")):
        scenario = replace(scenario_for(name), task_kind=task, duration=5.0)
        scenario = scenario.with_strategy("augmented")
        prepared = scenario.prepare()
        robot = prepared.robot
        with Viewer(robot) as viewer:
            viewer.show_desired_path(prepared.trajectory, prepared.q0, scenario.duration)
            prepared.run(observer=viewer.observer(math.inf))
            path = screenshot(
                viewer.url,
                HERE / f"viewer_{name}{'_pose' if task == 'pose' else ''}.png",
                robot.visual_geometry().ngeoms,
            )
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
