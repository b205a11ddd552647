"""Overrides: the entries of a scenario-file-shaped dict (a TOML file's tables, or the command line's
options) applied on top of a scenario.

The tables and keys are those of :mod:`nnac.setup.scenario`'s docstring.
"""

from __future__ import annotations

from dataclasses import fields, replace

import numpy as np

from nnac.checks import check_keys, shown
from nnac.control.controllers import NetworkShape, NeuralGains
from nnac.control.controllers.gains import SCHEDULE_KEYS
from nnac.exceptions import ConfigurationError
from nnac.model.obstacles import obstacles_from_tables
from nnac.setup.criterion_choice import check_spec
from nnac.setup.scenario import GAIN_MODES, Scenario
from nnac.setup.scenario_schema import check_types
from nnac.sim.plant_options import PlantOptions

#: The h rows' gains are set in [strategy] (kv, lam), next to the criterion they serve; their
#: schedule (h_mobility, h_rate_limit) is derived from the arm with the gains, not written in a file.
_GAIN_KEYS = {f.name for f in fields(NeuralGains)} - {"h_kv", "h_lam", *SCHEDULE_KEYS}
_SHAPE_KEYS = {f.name for f in fields(NetworkShape)} - {"input_bias"}  # the scenario's own key
_TABLES = {"robot", "trajectory", "strategy", "simulation", "controller", "disturbance", "plant"}
#: The array of tables beside them: ``[[obstacles]]`` (it replaces the scenario's obstacles).
_ARRAYS = {"obstacles"}


def apply_overrides(scenario: Scenario, table: dict[str, dict]) -> Scenario:
    """The scenario with the entries of a scenario-file-shaped dict applied on top.

    Raises:
        ConfigurationError: for an unknown table or key, or an invalid value.
    """
    try:
        return _apply_overrides(scenario, table)
    except (TypeError, ValueError) as error:  # a string where a number goes, and the like
        raise ConfigurationError(
            "scenario", f"an entry has the wrong type or value: {error}"
        ) from None


def _robot_changes(robot: dict) -> dict:
    check_keys(robot, {"name", "urdf", "tool", "axes", "task", "lock", "q0"}, "[robot]")
    if "name" in robot and "urdf" in robot:
        raise ConfigurationError("[robot]", "give either name or urdf, not both")
    changes: dict = {}
    if "name" in robot or "urdf" in robot:
        changes["robot_name"] = str(robot.get("name", robot.get("urdf")))
    for key, attribute in (("tool", "tool_frame"), ("axes", "axes"), ("task", "task_kind"),
                           ("lock", "locked_joints")):  # fmt: skip
        if key in robot:
            changes[attribute] = robot[key]
    if "q0" in robot:
        changes["q0"] = np.asarray(robot["q0"], dtype=float)
    return changes


def _controller_changes(scenario: Scenario, controller: dict) -> dict:
    controller = dict(controller)
    if "first_layer_sign" in controller:
        raise ConfigurationError(
            "controller.first_layer_sign", "is now called regressor_sign (same values)"
        )
    check_keys(
        controller,
        _GAIN_KEYS
        | _SHAPE_KEYS
        | {"gamma", "hidden", "adaptation", "backend", "gains", "input_bias"},
        "[controller]",
    )
    changes: dict = {}
    if "gains" in controller:
        mode = controller.pop("gains")
        if mode not in GAIN_MODES:
            raise ConfigurationError(
                "controller.gains", f"unknown {shown(mode)}; valid: {', '.join(GAIN_MODES)}"
            )
        changes["gain_mode"] = mode
    explicit = dict(scenario.gain_overrides)
    if "gamma" in controller:
        explicit.update(dict.fromkeys(NeuralGains.gamma_names(), controller.pop("gamma")))
    explicit.update({k: controller.pop(k) for k in list(controller) if k in _GAIN_KEYS})
    shape_changes = {k: controller.pop(k) for k in list(controller) if k in _SHAPE_KEYS}
    if "hidden" in controller:
        size = controller.pop("hidden")
        shape_changes.update(hidden_m=size, hidden_c=size, hidden_h=size)
    changes.update(
        gains=replace(scenario.gains, **explicit),
        gain_overrides=explicit,
        shape=replace(scenario.shape, **shape_changes),
    )
    if "adaptation" in controller and not isinstance(controller["adaptation"], bool):
        raise ConfigurationError(
            "controller.adaptation", f"must be true or false, got {shown(controller['adaptation'])}"
        )
    changes.update(controller)  # adaptation, backend, input_bias (typed by check_types)
    return changes


def _apply_overrides(scenario: Scenario, table: dict[str, dict]) -> Scenario:
    check_keys(table, _TABLES | _ARRAYS, "scenario")
    for name, value in table.items():
        if name not in _ARRAYS and not isinstance(value, dict):
            raise ConfigurationError(f"[{name}]", f"must be a table of keys, got {shown(value)}")
    check_types(table)
    changes = _robot_changes(dict(table.get("robot", {})))
    if "obstacles" in table:
        changes["obstacles"] = obstacles_from_tables(table["obstacles"])
    if "trajectory" in table:
        merged = dict(scenario.trajectory)
        if table["trajectory"].get("kind", merged.get("kind")) != merged.get("kind"):
            merged = {}
        merged.update(table["trajectory"])
        changes["trajectory"] = merged
    if "strategy" in table:
        changes["strategy"] = {**scenario.strategy, **table["strategy"]}
        if "criterion" in table["strategy"]:  # a user's class loaded now, not as the run starts
            check_spec(table["strategy"]["criterion"])
    simulation = table.get("simulation", {})
    check_keys(simulation, {"duration", "period", "integrator", "substeps", "joint_stops",
                             "max_log_gb"}, "[simulation]")  # fmt: skip
    changes.update(simulation)
    if "plant" in table:
        check_keys(table["plant"], {f.name for f in fields(PlantOptions)}, "[plant]")
        given = {k: tuple(v) if isinstance(v, list) else v for k, v in table["plant"].items()}
        changes["plant"] = replace(scenario.plant, **given).check()
    disturbance = table.get("disturbance", {})
    check_keys(disturbance, {"payload_kg", "payload_time", "velocity_noise"}, "[disturbance]")
    changes.update(disturbance)
    changes.update(_controller_changes(scenario, table.get("controller", {})))
    return replace(scenario, **changes)
