"""The scenario that ``nnac run``'s options describe: a scenario file or a named arm first, then the
options on top, each under the scenario-file key it sets; ``--obstacle`` adds to the file's
``[[obstacles]]``."""

from __future__ import annotations

import argparse
from dataclasses import replace

from nnac.exceptions import ConfigurationError
from nnac.model.obstacles import obstacles_from_texts
from nnac.setup.overrides import apply_overrides
from nnac.setup.presets import scenario_for
from nnac.setup.scenario import Scenario, default_scenario
from nnac.setup.scenario_file import load_scenario, validated

#: ``--input-bias`` in the scenario file's terms.
_INPUT_BIAS = {"auto": "auto", "on": True, "off": False}


def _given(pairs) -> dict:
    return {key: value for key, value in pairs if value is not None}


def with_obstacles(scenario: Scenario, texts) -> Scenario:
    """``scenario`` with the obstacles of every ``--obstacle`` text after its own (None: none),
    named on from them (``obstacle 3`` after a file's two).

    Raises:
        ConfigurationError: a bad text (:func:`nnac.model.obstacles.obstacle_from_text`).
    """
    if not texts:
        return scenario
    added = obstacles_from_texts(texts, len(scenario.obstacles) + 1)
    return replace(scenario, obstacles=tuple(scenario.obstacles) + added)


def plant_table(args: argparse.Namespace) -> dict:
    """The ``[plant]`` entries that ``--plant``, ``--armature`` … give (empty: none given)."""
    plant = _given((("engine", args.plant), ("armature", args.armature),
                    ("joint_damping", args.joint_damping), ("joint_friction", args.joint_friction),
                    ("mass_scale", args.mass_scale)))  # fmt: skip
    plant = {k: v[0] if isinstance(v, list) and len(v) == 1 else v for k, v in plant.items()}
    if args.contacts:
        plant["contacts"] = True
    return plant


def scenario_from_args(args: argparse.Namespace) -> Scenario:
    """The scenario that ``nnac run`` options describe (file first, then the options on top)."""
    if args.robot and args.urdf:
        raise ConfigurationError("--robot/--urdf", "give one of them, not both")
    obstacles_from_texts(args.obstacle)  # a bad --obstacle refused before the file is prepared
    if args.scenario:
        scenario = load_scenario(args.scenario)
    elif args.robot or args.urdf:
        scenario = scenario_for(str(args.urdf or args.robot))
    else:
        scenario = default_scenario()
    robot = _given((("tool", args.tool), ("axes", args.axes), ("task", args.task),
                    ("q0", args.q0)))  # fmt: skip
    if args.robot or args.urdf:
        robot["name"] = str(args.urdf or args.robot)
    if args.lock:
        robot["lock"] = dict(args.lock)
    trajectory = _given((("kind", args.trajectory), ("radius", args.radius),
                         ("period", args.circle_period), ("goal", args.goal),
                         ("duration", args.line_duration),
                         ("orientation_goal", args.orientation_goal),
                         ("orientation_duration", args.orientation_duration)))  # fmt: skip
    simulation = _given((("duration", args.duration), ("period", args.period),
                         ("integrator", args.integrator), ("substeps", args.substeps),
                         ("max_log_gb", args.max_log_gb)))  # fmt: skip
    if args.no_joint_stops:
        simulation["joint_stops"] = False
    controller = _given((("gains", args.gains), ("kv", args.kv), ("lam", args.lam),
                         ("gamma", args.gamma), ("kappa", args.kappa), ("k_theta", args.k_theta),
                         ("theta_max", args.theta_max), ("hidden", args.hidden),
                         ("seed", args.seed), ("regressor_sign", args.regressor_sign),
                         ("backend", args.backend),
                         ("input_bias", _INPUT_BIAS.get(args.input_bias))))  # fmt: skip
    if args.no_adaptation:
        controller["adaptation"] = False
    weights = (
        None
        if args.weights is None
        else (args.weights[0] if len(args.weights) == 1 else args.weights)
    )
    # "both" prepares each strategy in turn (commands._prepare_all); validate strategy 1 here
    strategy = _given((("kind", args.strategy if args.strategy != "both" else "cartesian"),
                       ("criterion", args.criterion), ("weights", weights),
                       ("limit_guard", args.limit_guard), ("kv", args.h_kv),
                       ("lam", args.h_lam)))  # fmt: skip
    table = {"robot": robot, "trajectory": trajectory, "strategy": strategy,
             "simulation": simulation, "controller": controller, "plant": plant_table(args)}  # fmt: skip
    scenario = with_obstacles(scenario, args.obstacle)
    return validated(apply_overrides(scenario, {k: v for k, v in table.items() if v}))
