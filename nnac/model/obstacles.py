"""Obstacles in the arm's world: spheres, boxes and capsules, fixed, in world coordinates [m].

A scenario file declares them as ``[[obstacles]]`` tables (:func:`obstacles_from_tables`) and the
command line as ``--obstacle`` (:func:`obstacle_from_text`); an :class:`Obstacle` built directly is
checked the same way. The ``clearance`` criterion keeps the arm's collision geometry away from
them; the viewer draws them.

- ``sphere``: ``center`` (3,), ``radius``.
- ``box``: ``center`` (3,), ``size`` (3,), the full edge lengths along the world axes.
- ``capsule``: ``center`` (3,), ``radius``, ``length`` (of its segment, between the centres of its
  end caps), along ``axis`` (3,), the world z axis by default (any length; kept as a unit vector).

Every coordinate and dimension is finite and within :data:`LARGEST`; radius, length and edge
lengths are > 0. Obstacles are counted from 1 in messages (``obstacles[1]`` is the first
``[[obstacles]]`` table) and named ``obstacle 1``, ``obstacle 2``, … in that order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from nnac.checks import shown
from nnac.exceptions import ConfigurationError

SHAPES = ("sphere", "box", "capsule")
#: The keys each shape's table takes (``axis`` is optional).
KEYS = {
    "sphere": ("shape", "center", "radius"),
    "box": ("shape", "center", "size"),
    "capsule": ("shape", "center", "radius", "length", "axis"),
}
#: Largest coordinate or dimension accepted [m]: beyond it a figure is a typo, not an obstacle.
LARGEST = 1e3
#: The most obstacles a scenario takes (each one is drawn, and checked at every step by a criterion
#: that keeps clear of them).
MAX_OBSTACLES = 1000
#: The most characters of an obstacle's name, and of a value its messages echo.
ECHO = 80
_Z = (0.0, 0.0, 1.0)


@dataclass(frozen=True)
class Obstacle:
    """One fixed obstacle (see the module docstring for each shape's fields), checked as it is made.

    Attributes:
        shape: ``"sphere"``, ``"box"`` or ``"capsule"``.
        center: Its centre [m], world, (3,).
        radius: Sphere or capsule radius [m] (0 for a box).
        size: A box's edge lengths [m], (3,) (zeros otherwise).
        length: A capsule's segment length [m] (0 otherwise).
        axis: A capsule's axis, world, (3,), made a unit vector ((0, 0, 1) otherwise).
        name: How messages and the viewer name it (``obstacle 1``, …).

    Raises:
        ConfigurationError: an unknown shape, a field of the wrong type or out of range, or one
            its shape does not take (a box's radius), named by ``name``.
    """

    shape: str
    center: tuple[float, float, float]
    radius: float = 0.0
    size: tuple[float, float, float] = (0.0, 0.0, 0.0)
    length: float = 0.0
    axis: tuple[float, float, float] = _Z
    name: str = field(default="obstacle")

    def __post_init__(self):
        if not isinstance(self.name, str) or not 0 < len(self.name) <= ECHO:
            raise ConfigurationError("obstacle", f"name must be 1–{ECHO} characters, got "
                                     f"{shown(self.name, ECHO)}")  # fmt: skip
        checked = _checked(self.shape, self.center, self.radius, self.size, self.length,
                           self.axis, self.name)  # fmt: skip
        for key, value in checked.items():
            object.__setattr__(self, key, value)

    def to_dict(self) -> dict:
        """The table a scenario file would hold for it (:func:`obstacle_from_table` reads it back)."""
        table: dict = {"shape": self.shape, "center": list(self.center)}
        if self.shape in ("sphere", "capsule"):
            table["radius"] = self.radius
        if self.shape == "box":
            table["size"] = list(self.size)
        if self.shape == "capsule":
            table["length"] = self.length
            table["axis"] = list(self.axis)
        return table


def _checked(shape, center, radius, size, length, axis, where: str) -> dict:
    """Every field of an obstacle checked and made floats, or one ConfigurationError at ``where``."""
    if not isinstance(shape, str) or shape not in SHAPES:
        raise ConfigurationError(
            where, f"shape must be one of {', '.join(SHAPES)}, got {shown(shape, ECHO)}"
        )
    fields = {"shape": shape, "center": _vector(center, where, "center")}
    if shape in ("sphere", "capsule"):
        fields["radius"] = _positive(radius, where, "radius")
    else:
        fields["size"] = _vector(size, where, "size")
        if min(fields["size"]) <= 0:
            raise ConfigurationError(where, f"size must be 3 numbers > 0 m, got {list(size)}")
    if shape == "capsule":
        fields["length"] = _positive(length, where, "length")
        direction = np.array(_vector(axis, where, "axis", unit=""))
        norm = float(np.linalg.norm(direction))
        if norm < 1e-9:
            raise ConfigurationError(where, f"axis must not be zero, got {list(axis)}")
        fields["axis"] = tuple(float(a) for a in direction / norm)
    unused = {"radius": (radius, 0.0), "size": (size, (0.0, 0.0, 0.0)), "length": (length, 0.0),
              "axis": (axis, _Z)}  # fmt: skip
    for key, (value, default) in unused.items():
        if key not in fields and not _is_default(value, default):
            raise ConfigurationError(where, f"a {shape} takes no {key}, got {shown(value, ECHO)}")
    return fields


def _is_default(value, default) -> bool:
    try:
        return bool(np.array_equal(np.asarray(value, dtype=float), np.asarray(default)))
    except (TypeError, ValueError, OverflowError):
        return False


def _vector(value, where: str, key: str, unit: str = "m") -> tuple[float, float, float]:
    try:
        count = len(value) if not isinstance(value, (str, bytes, dict)) else -1
    except TypeError:  # a number, a 0-d array
        count = -1
    if count != 3 or not all(_is_number(entry) for entry in value):
        raise ConfigurationError(
            where,
            f"{key} must be 3 numbers{f' [{unit}]' if unit else ''}, got {shown(value, ECHO)}",
        )
    return tuple(_number(entry, where, key, unit) for entry in value)  # type: ignore[return-value]


def _is_number(value) -> bool:
    return not isinstance(value, (bool, np.bool_)) and isinstance(
        value, (int, float, np.floating, np.integer)
    )


def _number(value, where: str, key: str, unit: str = "m") -> float:
    if not _is_number(value):
        raise ConfigurationError(
            where, f"{key} must be a number{f' [{unit}]' if unit else ''}, got {shown(value, ECHO)}"
        )
    try:
        number = float(value)
    except OverflowError:  # an integer beyond any float
        number = math.inf
    if not (math.isfinite(number) and abs(number) <= LARGEST):
        raise ConfigurationError(
            where, f"{key} must be finite and within ±{LARGEST:g} {unit}".rstrip()
            + f", got {shown(value, ECHO)}",
        )  # fmt: skip
    return number


def _positive(value, where: str, key: str) -> float:
    number = _number(value, where, key)
    if number <= 0:
        raise ConfigurationError(where, f"{key} must be > 0 m, got {shown(value, ECHO)}")
    return number


def obstacle_from_table(table, index: int = 1) -> Obstacle:
    """An :class:`Obstacle` from a scenario file's ``[[obstacles]]`` table (``index`` from 1, for
    messages and its name).

    Raises:
        ConfigurationError: one line naming the obstacle (``obstacles[index]``) and what is wrong.
    """
    where = f"obstacles[{index}]"
    if not isinstance(table, dict):
        raise ConfigurationError(where, f"must be a table with a shape, got {shown(table, ECHO)}")
    shape = table.get("shape")
    if not isinstance(shape, str) or shape not in SHAPES:
        raise ConfigurationError(
            where, f"shape must be one of {', '.join(SHAPES)}, got {shown(shape, ECHO)}"
        )
    unknown = sorted(str(key) for key in set(table) - set(KEYS[shape]))
    if unknown:
        raise ConfigurationError(where, f"a {shape} takes no key {shown(unknown[0], ECHO)} (its keys: "
                                 f"{', '.join(KEYS[shape])})")  # fmt: skip
    missing = [key for key in KEYS[shape] if key not in table and key != "axis"]
    if missing:
        raise ConfigurationError(where, f"a {shape} needs {' and '.join(missing)}")
    fields = _checked(shape, table["center"], table.get("radius", 0.0),
                      table.get("size", (0.0, 0.0, 0.0)), table.get("length", 0.0),
                      table.get("axis", _Z), where)  # fmt: skip
    return Obstacle(**fields, name=f"obstacle {index}")


def obstacles_from_tables(tables, first: int = 1) -> tuple[Obstacle, ...]:
    """The obstacles of a scenario file's ``[[obstacles]]`` array of tables, counted from ``first``.

    Raises:
        ConfigurationError: something other than an array of tables (``[obstacles]`` is one table,
            not an array), more than :data:`MAX_OBSTACLES`, or a bad table (see
            :func:`obstacle_from_table`).
    """
    if isinstance(tables, dict):
        raise ConfigurationError("obstacles", "write each obstacle as an [[obstacles]] table "
                                 "(two brackets: an array of tables), not [obstacles]")  # fmt: skip
    if not isinstance(tables, (list, tuple)):
        raise ConfigurationError(
            "obstacles", f"must be an array of [[obstacles]] tables, got {shown(tables, ECHO)}"
        )
    if len(tables) > MAX_OBSTACLES:
        raise ConfigurationError(
            "obstacles", f"{len(tables)} obstacles, more than the {MAX_OBSTACLES} a scenario takes"
        )
    return tuple(obstacle_from_table(table, first + k) for k, table in enumerate(tables))


def check_obstacles(obstacles) -> tuple[Obstacle, ...]:
    """A scenario's obstacles as a tuple, each an :class:`Obstacle` (a library user's
    ``Scenario(obstacles=...)`` is checked here, where a file's and the command line's were built).

    Raises:
        ConfigurationError: something that is not a list of obstacles, or more than
            :data:`MAX_OBSTACLES`.
    """
    if isinstance(obstacles, (str, bytes, dict)) or not hasattr(obstacles, "__iter__"):
        raise ConfigurationError(
            "obstacles", f"must be a list of Obstacle, got {shown(obstacles, ECHO)}"
        )
    obstacles = tuple(obstacles)
    if len(obstacles) > MAX_OBSTACLES:
        raise ConfigurationError(
            "obstacles",
            f"{len(obstacles)} obstacles, more than the {MAX_OBSTACLES} a scenario takes",
        )
    for k, obstacle in enumerate(obstacles, start=1):
        if not isinstance(obstacle, Obstacle):
            raise ConfigurationError(
                f"obstacles[{k}]", f"must be an Obstacle (obstacle_from_table makes one from a "
                f"table), got {shown(obstacle, ECHO)}",
            )  # fmt: skip
    return obstacles


#: The command line's forms, by shape: the numbers after ``shape:``.
TEXT_FORMS = {
    "sphere": "sphere:X,Y,Z,R",
    "box": "box:X,Y,Z,SX,SY,SZ",
    "capsule": "capsule:X,Y,Z,R,L[,AX,AY,AZ]",
}
_COUNTS = {"sphere": (4,), "box": (6,), "capsule": (5, 8)}


def obstacle_from_text(text: str, index: int = 1) -> Obstacle:
    """An :class:`Obstacle` from ``--obstacle``'s text: ``sphere:X,Y,Z,R``, ``box:X,Y,Z,SX,SY,SZ``
    (full edge lengths) or ``capsule:X,Y,Z,R,L[,AX,AY,AZ]`` (metres, world axes); ``index`` (from
    1) names it.

    Raises:
        ConfigurationError: one line, ``--obstacle TEXT: …`` (TEXT cut short), with the forms
            it takes.
    """
    where = f"--obstacle {shown(text, ECHO)}"
    if not isinstance(text, str):
        raise ConfigurationError(where, "must be text such as sphere:0.4,0,0.5,0.05")
    shape, _, numbers = text.partition(":")
    shape = shape.strip()
    if shape not in SHAPES or not numbers.strip():
        raise ConfigurationError(where, f"takes {'; '.join(TEXT_FORMS.values())}")
    parts = numbers.split(",")
    if len(parts) not in _COUNTS[shape]:
        raise ConfigurationError(
            where, f"a {shape} takes {TEXT_FORMS[shape]}, got {len(parts)} numbers"
        )
    try:
        values = [float(part) for part in parts]
    except ValueError:
        raise ConfigurationError(
            where, f"has a part that is not a number; a {shape} takes {TEXT_FORMS[shape]}"
        ) from None
    table: dict = {"shape": shape, "center": values[:3]}
    if shape == "sphere":
        table["radius"] = values[3]
    elif shape == "box":
        table["size"] = values[3:6]
    else:
        table["radius"], table["length"] = values[3], values[4]
        if len(values) == 8:
            table["axis"] = values[5:8]
    try:
        return obstacle_from_table(table, index)
    except ConfigurationError as error:  # named by the text, not by a table it never was
        raise ConfigurationError(where, str(error).partition(": ")[2]) from None


def obstacles_from_texts(texts, first: int = 1) -> tuple[Obstacle, ...]:
    """The obstacles of every ``--obstacle`` given (None: none), named from ``first`` on.

    Raises:
        ConfigurationError: more than :data:`MAX_OBSTACLES`, or a bad text
            (:func:`obstacle_from_text`).
    """
    texts = list(texts or ())
    if len(texts) > MAX_OBSTACLES:
        raise ConfigurationError(
            "--obstacle",
            f"given {len(texts)} times, more than the {MAX_OBSTACLES} a scenario takes",
        )
    return tuple(obstacle_from_text(text, first + k) for k, text in enumerate(texts))
