"""Obstacles in the arm's world: spheres, boxes and capsules, fixed, in world coordinates [m].

A scenario file declares them as ``[[obstacles]]`` tables and the command line as ``--obstacle``;
both come here (:func:`obstacle_from_table`, :func:`obstacle_from_text`). The ``clearance``
criterion keeps the arm's collision geometry away from them; the viewer draws them.

- ``sphere``: ``center`` (3,), ``radius``.
- ``box``: ``center`` (3,), ``size`` (3,), the full edge lengths along the world axes.
- ``capsule``: ``center`` (3,), ``radius``, ``length`` (of its segment, between the centres of its
  end caps), along ``axis`` (3,), the world z axis by default.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from nnac.exceptions import ConfigurationError

SHAPES = ("sphere", "box", "capsule")
#: The keys each shape's table takes.
KEYS = {
    "sphere": ("shape", "center", "radius"),
    "box": ("shape", "center", "size"),
    "capsule": ("shape", "center", "radius", "length", "axis"),
}
#: Largest coordinate or dimension accepted [m]: beyond it a figure is a typo, not an obstacle.
LARGEST = 1e3


@dataclass(frozen=True)
class Obstacle:
    """One fixed obstacle (see the module docstring for each shape's fields).

    Attributes:
        shape: ``"sphere"``, ``"box"`` or ``"capsule"``.
        center: Its centre [m], world, (3,).
        radius: Sphere or capsule radius [m] (0 for a box).
        size: A box's edge lengths [m], (3,) (zeros otherwise).
        length: A capsule's segment length [m] (0 otherwise).
        axis: A capsule's unit axis, world, (3,).
        name: How messages and the viewer name it (``obstacle 1``, …).
    """

    shape: str
    center: tuple[float, float, float]
    radius: float = 0.0
    size: tuple[float, float, float] = (0.0, 0.0, 0.0)
    length: float = 0.0
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    name: str = field(default="obstacle")

    def to_dict(self) -> dict:
        """The table a scenario file would hold for it."""
        table: dict = {"shape": self.shape, "center": list(self.center)}
        if self.shape in ("sphere", "capsule"):
            table["radius"] = self.radius
        if self.shape == "box":
            table["size"] = list(self.size)
        if self.shape == "capsule":
            table["length"] = self.length
            table["axis"] = list(self.axis)
        return table


def _vector(value, where: str, key: str) -> tuple[float, float, float]:
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != 3:
        raise ConfigurationError(where, f"{key} must be 3 numbers [m], got {_short(value)}")
    numbers = tuple(_number(entry, where, key) for entry in value)
    return numbers  # type: ignore[return-value]


def _number(value, where: str, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ConfigurationError(where, f"{key} must be a number [m], got {_short(value)}")
    number = float(value)
    if not (math.isfinite(number) and abs(number) <= LARGEST):
        raise ConfigurationError(
            where, f"{key} must be finite and within ±{LARGEST:g} m, got {value!r}"
        )
    return number


def _positive(value, where: str, key: str) -> float:
    number = _number(value, where, key)
    if number <= 0:
        raise ConfigurationError(where, f"{key} must be > 0 m, got {value!r}")
    return number


def _short(value) -> str:
    text = repr(value)
    return text if len(text) <= 80 else f"{text[:80]}… ({len(text)} characters)"


def obstacle_from_table(table, index: int = 1) -> Obstacle:
    """An :class:`Obstacle` from a scenario file's ``[[obstacles]]`` table (``index`` from 1, for
    messages).

    Raises:
        ConfigurationError: one line naming the obstacle and what is wrong with it.
    """
    where = f"obstacles[{index}]"
    if not isinstance(table, dict):
        raise ConfigurationError(where, f"must be a table with a shape, got {_short(table)}")
    shape = table.get("shape")
    if shape not in SHAPES:
        raise ConfigurationError(
            where, f"shape must be one of {', '.join(SHAPES)}, got {_short(shape)}"
        )
    unknown = sorted(set(table) - set(KEYS[shape]))
    if unknown:
        raise ConfigurationError(
            where, f"a {shape} takes no key {unknown[0]!r} (its keys: {', '.join(KEYS[shape])})"
        )
    for key in KEYS[shape]:
        if key not in table and key != "axis":
            raise ConfigurationError(where, f"a {shape} needs {key}")
    name = f"obstacle {index}"
    center = _vector(table["center"], where, "center")
    if shape == "sphere":
        return Obstacle(
            "sphere", center, radius=_positive(table["radius"], where, "radius"), name=name
        )
    if shape == "box":
        size = _vector(table["size"], where, "size")
        if min(size) <= 0:
            raise ConfigurationError(where, f"size must be 3 numbers > 0 m, got {list(size)}")
        return Obstacle("box", center, size=size, name=name)
    axis = np.array(_vector(table.get("axis", (0.0, 0.0, 1.0)), where, "axis"))
    norm = float(np.linalg.norm(axis))
    if norm < 1e-9:
        raise ConfigurationError(where, "axis must not be zero")
    return Obstacle(
        "capsule", center, radius=_positive(table["radius"], where, "radius"),
        length=_positive(table["length"], where, "length"),
        axis=tuple(float(a) for a in axis / norm), name=name,
    )  # fmt: skip


#: The command line's forms, by shape: the numbers after ``shape:``.
TEXT_FORMS = {
    "sphere": "sphere:X,Y,Z,R",
    "box": "box:X,Y,Z,SX,SY,SZ",
    "capsule": "capsule:X,Y,Z,R,L[,AX,AY,AZ]",
}


def obstacle_from_text(text: str, index: int = 1) -> Obstacle:
    """An :class:`Obstacle` from ``--obstacle``'s text: ``sphere:X,Y,Z,R``, ``box:X,Y,Z,SX,SY,SZ``
    or ``capsule:X,Y,Z,R,L[,AX,AY,AZ]`` (metres, world axes).

    Raises:
        ConfigurationError: one line with the forms it takes.
    """
    where = f"--obstacle {_short(text)}"
    forms = "; ".join(TEXT_FORMS.values())
    shape, _, numbers = str(text).partition(":")
    if shape not in SHAPES or not numbers:
        raise ConfigurationError(where, f"takes {forms}")
    try:
        values = [float(part) for part in numbers.split(",")]
    except ValueError:
        raise ConfigurationError(
            where, f"has a part that is not a number; it takes {forms}"
        ) from None
    counts = {"sphere": (4,), "box": (6,), "capsule": (5, 8)}[shape]
    if len(values) not in counts:
        raise ConfigurationError(where, f"a {shape} takes {TEXT_FORMS[shape]}")
    table: dict = {"shape": shape, "center": values[:3]}
    if shape == "sphere":
        table["radius"] = values[3]
    elif shape == "box":
        table["size"] = values[3:6]
    else:
        table["radius"], table["length"] = values[3], values[4]
        if len(values) == 8:
            table["axis"] = values[5:8]
    return obstacle_from_table(table, index)
