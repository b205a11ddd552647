"""The type of every scenario entry, checked before any is used: ``kv = "20"`` is not a number.

TOML gives strings, booleans, integers, floats, arrays and tables; Python would turn ``"20"`` into
20.0 and ``"no"`` into True without a word. :func:`check_types` refuses every entry whose TOML type
is not the one its key takes, naming the key, the value and what it should be.
"""

from __future__ import annotations

import math
import sys
from dataclasses import fields

from nnac.checks import shown
from nnac.control.controllers import NetworkShape, NeuralGains
from nnac.control.controllers.gains import SCHEDULE_KEYS
from nnac.exceptions import ConfigurationError

#: Kinds: "number" (an int or float), "count" (a whole number), "numbers" (a number or a list of
#: numbers), "list" (a list of numbers), "bool", "text", "auto" (the string "auto"), "table" (of
#: joint name → number), "named" (a table with a string ``name`` and any other keys: a criterion
#: and its parameters), "terms" (a list of strings and such tables: a sum of criteria); "a|b"
#: takes either.
SCHEMA: dict[str, dict[str, str]] = {
    "robot": {"name": "text", "urdf": "text", "tool": "text", "axes": "text", "task": "text",
              "lock": "table", "q0": "list"},
    "trajectory": {"kind": "text", "radius": "number|auto", "period": "number",
                   "plane": "text", "centre": "list", "u": "list", "v": "list", "clockwise": "bool",
                   "goal": "list", "offset": "list", "start": "list", "duration": "number",
                   "delay": "number", "orientation_goal": "list",
                   "orientation_duration": "number", "orientation_delay": "number"},
    "strategy": {"kind": "text", "criterion": "text|named|terms", "rest": "list",
                 "weights": "numbers|auto", "limit_guard": "number|auto", "kv": "numbers", "lam": "numbers"},
    "plant": {"engine": "text", "armature": "numbers", "joint_damping": "numbers",
              "joint_friction": "numbers", "mass_scale": "number", "contacts": "bool"},
    "disturbance": {"payload_kg": "number", "payload_time": "number", "velocity_noise": "number"},
    "simulation": {"duration": "number", "period": "number", "integrator": "text",
                   "substeps": "count", "joint_stops": "bool", "max_log_gb": "number"},
    "controller": {
        **{f.name: "numbers" if "tuple" in str(f.type) else "number"
           for f in fields(NeuralGains)
           if f.name not in ("h_kv", "h_lam", "regressor_sign", "h_torque_share", *SCHEDULE_KEYS)},
        **{f.name: "count" if f.type == "int" else "number" for f in fields(NetworkShape)
           if f.name != "input_bias"},
        "input_bias": "bool|auto", "regressor_sign": "text", "gamma": "number", "hidden": "count", "adaptation": "bool",
        "backend": "text", "gains": "text", "h_torque_share": "bool",
    },
}  # fmt: skip
_WHAT = {"number": "a number", "count": "a whole number", "numbers": "a number or a list of numbers",
         "list": "a list of numbers", "bool": "true or false", "text": "a string",
         "table": "a table of joint = value", "auto": '"auto"',
         "named": 'a table { name = "module:Class", parameter = value, ... }',
         "terms": 'a list of such names and tables (a sum)'}  # fmt: skip


def _is_number(value) -> bool:
    """An int or float, and not a bool; an integer beyond any float (TOML has no bound) is not."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    return isinstance(value, float) or abs(value) <= sys.float_info.max


def _matches(value, kind: str) -> bool:
    if kind == "number":
        return _is_number(value)
    if kind == "count":
        return isinstance(value, int) and not isinstance(value, bool)
    if kind == "list":
        return isinstance(value, (list, tuple)) and all(_is_number(v) for v in value)
    if kind == "numbers":
        return _is_number(value) or _matches(value, "list")
    if kind == "bool":
        return isinstance(value, bool)
    if kind == "text":
        return isinstance(value, str)
    if kind == "auto":
        return value == "auto"
    if kind == "named":
        return isinstance(value, dict) and isinstance(value.get("name"), str)
    if kind == "terms":
        return (
            isinstance(value, list)
            and bool(value)
            and all(_matches(v, "text") or _matches(v, "named") for v in value)
        )
    return isinstance(value, dict) and all(
        isinstance(k, str) and _is_number(v) and math.isfinite(v) for k, v in value.items()
    )


def check_types(table: dict) -> None:
    """Refuse an entry of ``table`` (scenario-file shaped) whose type its key does not take.

    Unknown tables and keys are left to the caller (they are refused there, with the valid ones).

    Raises:
        ConfigurationError: ``table.key: must be …, got …``.
    """
    for name, entries in table.items():
        schema = SCHEMA.get(name)
        if schema is None or not isinstance(entries, dict):
            continue
        for key, value in entries.items():
            kinds = schema.get(key)
            if kinds is None or any(_matches(value, kind) for kind in kinds.split("|")):
                continue
            wanted = " or ".join(_WHAT[kind] for kind in kinds.split("|"))
            raise ConfigurationError(f"{name}.{key}", f"must be {wanted}, got {shown(value)}")
