"""Scenario files and overrides: TOML tables (or the command line's options) on top of a scenario.

The tables and keys are those of :mod:`nnac.scenario`'s docstring. :func:`apply_overrides` applies
such a dict; :func:`load_scenario` reads a file; :func:`validated` builds a scenario's pieces once so
that a wrong entry is reported before a run starts.
"""

from __future__ import annotations

import sys
from dataclasses import fields, replace
from pathlib import Path

import numpy as np

from nnac.checks import check_keys
from nnac.controllers import NetworkShape, NeuralGains
from nnac.exceptions import ConfigurationError
from nnac.scenario import GAIN_MODES, Scenario, default_scenario
from nnac.scenario_schema import check_types

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: The h rows' gains are set in [strategy] (kv, lam), next to the criterion they serve.
_GAIN_KEYS = {f.name for f in fields(NeuralGains)} - {"h_kv", "h_lam"}
_SHAPE_KEYS = {f.name for f in fields(NetworkShape)}
#: A scenario file is a few hundred bytes; anything this large is not one.
MAX_FILE_BYTES = 1_000_000
_TABLES = {"robot", "trajectory", "strategy", "simulation", "controller", "disturbance"}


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
        _GAIN_KEYS | _SHAPE_KEYS | {"gamma", "hidden", "adaptation", "backend", "gains"},
        "[controller]",
    )
    changes: dict = {}
    if "gains" in controller:
        mode = controller.pop("gains")
        if mode not in GAIN_MODES:
            raise ConfigurationError(
                "controller.gains", f"unknown {mode!r}; valid: {', '.join(GAIN_MODES)}"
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
            "controller.adaptation", f"must be true or false, got {controller['adaptation']!r}"
        )
    changes.update(controller)  # adaptation, backend
    return changes


def _apply_overrides(scenario: Scenario, table: dict[str, dict]) -> Scenario:
    check_keys(table, _TABLES, "scenario")
    for name, value in table.items():
        if not isinstance(value, dict):
            raise ConfigurationError(f"[{name}]", f"must be a table of keys, got {value!r}"[:300])
    check_types(table)
    changes = _robot_changes(dict(table.get("robot", {})))
    if "trajectory" in table:
        merged = dict(scenario.trajectory)
        if table["trajectory"].get("kind", merged.get("kind")) != merged.get("kind"):
            merged = {}
        merged.update(table["trajectory"])
        changes["trajectory"] = merged
    if "strategy" in table:
        changes["strategy"] = {**scenario.strategy, **table["strategy"]}
    simulation = table.get("simulation", {})
    check_keys(simulation, {"duration", "period", "integrator", "substeps", "joint_stops",
                             "max_log_gb"}, "[simulation]")  # fmt: skip
    changes.update(simulation)
    disturbance = table.get("disturbance", {})
    check_keys(disturbance, {"payload_kg", "payload_time", "velocity_noise"}, "[disturbance]")
    changes.update(disturbance)
    changes.update(_controller_changes(scenario, table.get("controller", {})))
    return replace(scenario, **changes)


def load_scenario(path: str | Path, base: Scenario | None = None) -> Scenario:
    """Read a TOML scenario file on top of ``base`` (the default scenario).

    A relative ``urdf`` path in the file is taken relative to the file's folder.

    Raises:
        ConfigurationError: a missing file, invalid TOML, or an unknown or invalid entry.
    """
    return validated(scenario_from_table(read_table(path), base))


def read_table(path: str | Path) -> dict:
    """A TOML scenario file as a dict of tables, a relative ``urdf`` made absolute.

    Raises:
        ConfigurationError: a missing, oversized, non-UTF-8 or invalid TOML file.
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigurationError("scenario", f"{path}: no such file")
    if path.stat().st_size > MAX_FILE_BYTES:
        raise ConfigurationError(
            "scenario", f"{path}: {path.stat().st_size} bytes, more than a scenario file's "
            f"{MAX_FILE_BYTES}",
        )  # fmt: skip
    try:
        table = tomllib.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError as error:
        raise ConfigurationError(
            "scenario", f"{path}: not a UTF-8 text file (byte {error.start})"
        ) from None
    except RecursionError:
        raise ConfigurationError(
            "scenario", f"{path}: nested too deeply to be a scenario"
        ) from None
    except tomllib.TOMLDecodeError as error:
        raise ConfigurationError("scenario", f"{path}: invalid TOML: {error}") from None
    robot = table.get("robot", {})
    if isinstance(robot, dict) and "urdf" in robot and not Path(str(robot["urdf"])).is_absolute():
        robot["urdf"] = str((path.parent / str(robot["urdf"])).resolve())
    return table


def scenario_from_table(table: dict, base: Scenario | None = None) -> Scenario:
    """The scenario a file's tables describe, on top of ``base`` (for a named arm, its preset, as
    ``nnac run --robot NAME`` starts from; else the default scenario). Not yet prepared.

    Raises:
        ConfigurationError: an unknown or invalid entry.
    """
    from nnac.presets import scenario_for

    robot = table.get("robot", {})
    if base is None:
        name = (robot.get("name") or robot.get("urdf")) if isinstance(robot, dict) else None
        base = scenario_for(str(name)) if name else default_scenario()
    return apply_overrides(base, table)


def validated(scenario: Scenario) -> Scenario:
    """The scenario, after preparing it once (:meth:`Scenario.prepare`: every piece built and
    checked, nothing simulated).

    Raises:
        ConfigurationError: for any entry of the wrong type or value, named as well as Python
            allows (a scenario file's numbers that are strings, say), and for whatever
            :func:`nnac.preparation.prepare` refuses.
    """
    try:
        scenario.prepare()  # it checks the duration and period first
    except (TypeError, ValueError) as error:
        raise ConfigurationError(
            "scenario", f"an entry has the wrong type or value: {error}"
        ) from None
    return scenario
