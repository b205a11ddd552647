"""A sweep's specification: a scenario plus a ``[sweep]`` table of dotted keys to lists of values.

A SPEC file is a scenario file (the same tables and keys as ``nnac run --scenario``) with one more
table::

    [sweep]
    mode = "grid"                      # every combination (default), or "zip": the i-th of each
    "controller.seed" = [0, 1, 2, 3]
    "strategy.kind" = ["cartesian", "augmented"]
    "disturbance.payload_kg" = [0.0, 0.5, 1.0]

Every key names a scenario entry as ``table.key``; every value list is non-empty and of the type
that entry takes. :func:`load_spec` checks all of it, and builds every case's scenario (without
preparing it), before any case runs: a bad SPEC is one error line, not a failed sweep. Each case is
keyed by a hash of its full scenario, so that a rerun into the same folder can skip what is done.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import dataclass
from pathlib import Path

from nnac.checks import checked_path, label, shown
from nnac.exceptions import ConfigurationError
from nnac.model import catalog
from nnac.setup.criterion_loading import resolved_spec
from nnac.setup.scenario_file import read_table, scenario_from_table
from nnac.setup.scenario_schema import SCHEMA

#: How the value lists combine.
MODES = ("grid", "zip")
#: The most cases one sweep may have (its table and results are held in memory).
MAX_CASES = 100_000


@dataclass(frozen=True)
class SweepCase:
    """One case of a sweep.

    Attributes:
        index: Its position in the sweep (0, 1, …).
        values: The swept values, by dotted key.
        table: The scenario-file tables of the case (the SPEC's, the swept values on top).
        key: A hash of the case's whole scenario (16 hex digits): what a rerun skips by.
    """

    index: int
    values: dict
    table: dict
    key: str


@dataclass(frozen=True)
class SweepSpec:
    """A parsed SPEC: the scenario's tables, the swept keys and their values, the mode.

    Attributes:
        base: The scenario-file tables, without ``[sweep]``.
        keys: The swept dotted keys, in file order.
        values: One list of values per key.
        mode: ``"grid"`` or ``"zip"``.
        cases: Every case, in order.
    """

    base: dict
    keys: tuple[str, ...]
    values: tuple[tuple, ...]
    mode: str
    cases: tuple[SweepCase, ...]


def load_spec(path: str | Path) -> SweepSpec:
    """Read and check a SPEC file, and build every case (see the module docstring). A relative
    criterion file (``"file.py:Class"``, in ``[strategy]`` or swept) is taken relative to its folder.

    Raises:
        ConfigurationError: a missing or invalid file, no ``[sweep]`` table, an unknown key, an
            empty list, a value of the wrong type, zipped lists of different lengths, too many
            cases, an unknown robot.
    """
    table = read_table(path)
    sweep = table.pop("sweep", None)
    if not isinstance(sweep, dict):
        raise ConfigurationError(
            "sweep", f"{shown(Path(path))}: no [sweep] table of keys to lists of values"
        )
    criteria = sweep.get("strategy.criterion")
    if isinstance(criteria, list):  # criterion files relative to the SPEC, as in its [strategy]
        sweep["strategy.criterion"] = [resolved_spec(c, Path(path).parent) for c in criteria]
    return spec_from_tables(table, sweep)


def spec_from_tables(base: dict, sweep: dict) -> SweepSpec:
    """The :class:`SweepSpec` of scenario tables ``base`` and a ``[sweep]`` table (see
    :func:`load_spec`)."""
    sweep = dict(sweep)
    mode = sweep.pop("mode", "grid")
    if mode not in MODES:
        raise ConfigurationError("sweep.mode", f"unknown {shown(mode)}; valid: {', '.join(MODES)}")
    if not sweep:
        raise ConfigurationError("sweep", 'names no key to sweep (give "table.key" = [values])')
    keys, values = tuple(sweep), tuple(_checked_values(key, value) for key, value in sweep.items())
    if mode == "zip" and len({len(v) for v in values}) > 1:
        lengths = ", ".join(f"{k} {len(v)}" for k, v in zip(keys, values))
        raise ConfigurationError("sweep", f"zipped lists must have one length, got {lengths}")
    count = len(values[0]) if mode == "zip" else math.prod(len(v) for v in values)
    if count > MAX_CASES:
        raise ConfigurationError("sweep", f"{count} cases, more than the {MAX_CASES} a sweep takes")
    combos = zip(*values) if mode == "zip" else itertools.product(*values)
    cases = tuple(_case(index, base, dict(zip(keys, combo))) for index, combo in enumerate(combos))
    return SweepSpec(base, keys, values, mode, cases)


def _checked_values(key, value) -> tuple:
    where = f"sweep.{label(key)}"
    if not isinstance(key, str) or key.count(".") != 1:
        raise ConfigurationError(where, 'a swept key is "table.key", e.g. "controller.seed"')
    table, entry = key.split(".")
    if table not in SCHEMA:
        raise ConfigurationError(
            where, f"unknown table {shown(table)}; valid: {', '.join(sorted(SCHEMA))}"
        )
    if entry not in SCHEMA[table]:
        raise ConfigurationError(
            where,
            f"unknown key {shown(entry)} of [{table}]; valid: {', '.join(sorted(SCHEMA[table]))}",
        )
    if not isinstance(value, list) or not value:
        raise ConfigurationError(where, f"must be a non-empty list of values, got {shown(value)}")
    return tuple(value)


def _case(index: int, base: dict, values: dict) -> SweepCase:
    table = {name: dict(entries) if isinstance(entries, dict) else entries
             for name, entries in base.items()}  # fmt: skip
    for key, value in values.items():
        name, entry = key.split(".")
        table.setdefault(name, {})[entry] = value
    where = ", ".join(f"{k} = {shown(v)}" for k, v in values.items())
    try:
        scenario = scenario_from_table(table)  # every key and type checked; nothing built yet
    except ConfigurationError as error:
        raise ConfigurationError(f"sweep case {index} ({where})", str(error)) from None
    _check_robot(scenario.robot_name, index, where)
    description = json.dumps(scenario.to_dict(), sort_keys=True, default=str)
    return SweepCase(index, values, table, hashlib.sha256(description.encode()).hexdigest()[:16])


def _check_robot(name: str, index: int, where: str) -> None:
    if name in catalog.robot_names() or checked_path(name, f"sweep case {index}: robot").is_file():
        return
    raise ConfigurationError(
        f"sweep case {index} ({where})",
        f"robot {shown(name)} is neither a name nnac knows (nnac info --list) nor a URDF file",
    )
