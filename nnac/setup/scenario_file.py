"""Scenario files: TOML tables on top of a scenario.

The tables and keys are those of :mod:`nnac.setup.scenario`'s docstring, applied by
:func:`nnac.setup.overrides.apply_overrides`. :func:`load_scenario` reads a file; :func:`validated`
builds a scenario's pieces once so that a wrong entry is reported before a run starts.
"""

from __future__ import annotations

import sys
from pathlib import Path

from nnac.checks import SHOWN_CHARS, checked_path, one_line, shown
from nnac.exceptions import ConfigurationError
from nnac.setup.criterion_loading import resolved_spec
from nnac.setup.overrides import apply_overrides
from nnac.setup.presets import scenario_for
from nnac.setup.scenario import Scenario, default_scenario

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: A scenario file is a few hundred bytes; anything this large is not one.
MAX_FILE_BYTES = 1_000_000


def load_scenario(path: str | Path, base: Scenario | None = None) -> Scenario:
    """Read a TOML scenario file on top of ``base`` (the default scenario).

    A relative ``urdf`` path in the file, and a relative ``criterion = "file.py:Class"``, are
    taken relative to the file's folder.

    Raises:
        ConfigurationError: a missing file, invalid TOML, or an unknown or invalid entry.
    """
    return validated(scenario_from_table(read_table(path), base))


def read_table(path: str | Path) -> dict:
    """A TOML scenario file as a dict of tables, a relative ``urdf`` or criterion file made absolute.

    Raises:
        ConfigurationError: a missing, oversized, non-UTF-8 or invalid TOML file; a path (of the
            file, or its ``urdf`` or robot ``name``) with a control character.
    """
    path = checked_path(path, "scenario")
    if not path.is_file():
        raise ConfigurationError("scenario", f"{shown(path)}: no such file")
    if path.stat().st_size > MAX_FILE_BYTES:
        raise ConfigurationError(
            "scenario", f"{shown(path)}: {path.stat().st_size} bytes, more than a scenario file's "
            f"{MAX_FILE_BYTES}",
        )  # fmt: skip
    try:
        table = tomllib.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError as error:
        raise ConfigurationError(
            "scenario", f"{shown(path)}: not a UTF-8 text file (byte {error.start})"
        ) from None
    except RecursionError:
        raise ConfigurationError(
            "scenario", f"{shown(path)}: nested too deeply to be a scenario"
        ) from None
    except ValueError as error:  # TOMLDecodeError, or an integer of more than 4300 digits
        raise ConfigurationError(
            "scenario", f"{shown(path)}: invalid TOML: {one_line(str(error), SHOWN_CHARS)}"
        ) from None
    robot = table.get("robot", {})
    _check_robot_paths(robot)
    if (
        isinstance(robot, dict)
        and isinstance(robot.get("urdf"), str)
        and not Path(robot["urdf"]).is_absolute()
    ):
        robot["urdf"] = str((path.parent / str(robot["urdf"])).resolve())
    strategy = table.get("strategy", {})
    if isinstance(strategy, dict) and "criterion" in strategy:
        strategy["criterion"] = resolved_spec(strategy["criterion"], path.parent)
    return table


def scenario_from_table(table: dict, base: Scenario | None = None) -> Scenario:
    """The scenario a file's tables describe, on top of ``base`` (for a named arm, its preset, as
    ``nnac run --robot NAME`` starts from; else the default scenario). Not yet prepared.

    Raises:
        ConfigurationError: an unknown or invalid entry.
    """
    robot = table.get("robot", {})
    _check_robot_paths(robot)
    if base is None:
        name = (robot.get("name") or robot.get("urdf")) if isinstance(robot, dict) else None
        base = scenario_for(str(name)) if name else default_scenario()
    return apply_overrides(base, table)


def _check_robot_paths(robot) -> None:
    """Refuse a ``[robot]`` ``name`` or ``urdf`` (a catalog name or a URDF path) that holds a
    control character, naming the key (other types are refused by the schema, naming it too)."""
    if isinstance(robot, dict):
        for key in ("name", "urdf"):
            if isinstance(robot.get(key), str):
                checked_path(robot[key], f"robot.{key}")


def validated(scenario: Scenario) -> Scenario:
    """The scenario, after preparing it once (:meth:`Scenario.prepare`: every piece built and
    checked, nothing simulated).

    Raises:
        ConfigurationError: for any entry of the wrong type or value, named as well as Python
            allows (a scenario file's numbers that are strings, say), and for whatever
            :func:`nnac.setup.preparation.prepare` refuses.
    """
    try:
        scenario.prepare()  # it checks the duration and period first
    except (TypeError, ValueError) as error:
        raise ConfigurationError(
            "scenario", f"an entry has the wrong type or value: {error}"
        ) from None
    return scenario
