"""What each catalog arm runs by default, and the default for a user's URDF.

:data:`ROBOT_PRESETS` holds scenario-file tables over the paper's scenario. planar3r keeps the paper's
scenario, its strategy 1 and its gains exactly. Panda, UR5 and xArm7 (example-robot-data) run a position task of their tool
frame from the catalog's start posture (away from singularities and joint limits) along a vertical
circle of radius 0.1 m and period 5 s, under the strategy that suits them (``"auto"``: strategy 2
where the arm is redundant), with the rest-posture criterion at the start for strategy 2 and gains
derived from the URDF (:mod:`nnac.setup.tuning`), like any other arm: no gain in them is tuned by hand.

A URDF named by path gets the same with nothing chosen by hand: the start posture from
:mod:`nnac.model.posture`, the circle sized and placed by :mod:`nnac.setup.placement`.
"""

from __future__ import annotations

from dataclasses import replace

from nnac.setup.overrides import apply_overrides
from nnac.setup.scenario import Scenario, default_scenario

_VERTICAL_CIRCLE = {
    "kind": "circle",
    "radius": 0.1,
    "period": 5.0,
    "u": [1.0, 0.0, 0.0],
    "v": [0.0, 0.0, 1.0],
}
#: Every arm but the paper's runs the strategy that suits it (strategy 2 where it is redundant).
_DERIVED = {"kind": "auto", "criterion": "rest_posture"}
ROBOT_PRESETS: dict[str, dict] = {
    "planar3r": {},
    "panda": {
        "robot": {"name": "panda"},
        "trajectory": _VERTICAL_CIRCLE,
        "strategy": _DERIVED,
        "controller": {"gains": "auto"},
    },
    "ur5": {
        "robot": {"name": "ur5"},
        "trajectory": _VERTICAL_CIRCLE,
        "strategy": _DERIVED,
        "controller": {"gains": "auto"},
    },
    "xarm7": {
        "robot": {"name": "xarm7"},
        "trajectory": _VERTICAL_CIRCLE,
        "strategy": _DERIVED,
        "controller": {"gains": "auto"},
    },
}
#: The path of an arm with no preset: a circle whose radius and plane :mod:`nnac.setup.placement` chooses.
AUTO_CIRCLE = {"kind": "circle", "radius": "auto", "plane": "auto", "period": 5.0}


def scenario_for(robot: str) -> Scenario:
    """The default scenario adapted to a catalog arm (:data:`ROBOT_PRESETS`), or to a URDF path."""
    preset = ROBOT_PRESETS.get(robot)
    if preset is None:
        return replace(
            default_scenario(),
            robot_name=robot,
            trajectory=dict(AUTO_CIRCLE),
            strategy=dict(_DERIVED),
            gain_mode="auto",
        )
    return apply_overrides(default_scenario(), preset)
