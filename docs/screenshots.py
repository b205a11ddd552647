"""Make the README's viewer screenshots: planar3r and the Panda in Meshcat, after 5 s of strategy 2,
and the Panda on a pose task (its tool and desired frames drawn).

    python docs/screenshots.py        # needs Debian's chromium

Writes docs/viewer_planar3r.png, docs/viewer_panda.png, docs/viewer_panda_pose.png and
docs/viewer_panda_obstacle.png (examples/obstacle_panda.toml: the sphere and the arm kept clear).
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

from nnac.setup.presets import scenario_for
from nnac.setup.scenario_file import load_scenario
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
    obstacle_scene()


def obstacle_scene() -> None:
    """The Panda with examples/obstacle_panda.toml's sphere, after 5 s of the run."""
    scenario = replace(
        load_scenario(HERE.parent / "examples" / "obstacle_panda.toml"), duration=5.0
    )
    prepared = scenario.prepare()
    with Viewer(prepared.robot) as viewer:
        viewer.show_desired_path(prepared.trajectory, prepared.q0, scenario.duration)
        viewer.show_obstacles(scenario.obstacles)
        prepared.run(observer=viewer.observer(math.inf))
        path = screenshot(viewer.url, HERE / "viewer_panda_obstacle.png",
                          prepared.robot.visual_geometry().ngeoms)  # fmt: skip
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
