"""``nnac info --list``: one line per arm nnac knows by name (:func:`nnac.model.catalog.robot_names`).

A line gives the arm's joints on the task chain n (after locking the joints off the base→tool chain),
its reach [m] (:func:`nnac.model.reach.reach`), its tool frame and default task axes. Each URDF is loaded,
but no start posture is chosen and no scenario prepared: the whole list takes a second or two. An arm
that does not load is listed with the reason instead.
"""

from __future__ import annotations

import warnings
from typing import NamedTuple

from nnac.exceptions import NnacError, NnacWarning
from nnac.model import catalog
from nnac.model.reach import reach
from nnac.model.robot import Robot

#: A reason longer than this is cut [characters].
REASON_LENGTH = 80


class ArmRow(NamedTuple):
    """One line of the list."""

    name: str
    """The catalog name."""
    tool: str
    """The default tool frame ("?" when the name does not resolve)."""
    axes: str
    """The default task axes, e.g. ``"xyz"`` ("?" when the name does not resolve)."""
    n: int | None
    """Joints of the task chain after locking; None when the arm did not load."""
    reach: float | None
    """Radius of a sphere around the first joint that holds every tool position [m]; or None."""
    warnings: int
    """How many :class:`nnac.exceptions.NnacWarning` loading the URDF gave."""
    problem: str | None
    """Why the arm did not load (one short line), or None."""


def arm_row(name: str) -> ArmRow:
    """The line of one named arm: its URDF loaded with the catalog's defaults, no posture chosen."""
    try:
        spec = catalog.resolve(name)
    except NnacError as error:
        return ArmRow(name, "?", "?", None, None, 0, _reason(error))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", NnacWarning)
        try:
            robot = Robot.load(name)
            radius = reach(robot)[1]
        except NnacError as error:
            problem = _reason(error)
        else:
            problem = None
    count = sum(issubclass(w.category, NnacWarning) for w in caught)
    if problem is not None:
        return ArmRow(name, spec.tool_frame, spec.axes, None, None, count, problem)
    return ArmRow(name, robot.tool_frame, robot.axes, robot.n, radius, count, None)


def arm_rows() -> list[ArmRow]:
    """Every named arm's line, in the order of :func:`nnac.model.catalog.robot_names`."""
    return [arm_row(name) for name in catalog.robot_names()]


def arm_lines(rows: list[ArmRow]) -> list[str]:
    """The list as printed: a header, one line per row, and a line on the presets."""
    name_width = max([len("name"), *(len(row.name) for row in rows)]) + 2
    tool_width = max([len("tool frame"), *(len(row.tool) for row in rows)]) + 2
    lines = [f"{'name':<{name_width}}{'n':>2}{'reach [m]':>11}  {'tool frame':<{tool_width}}axes"]
    for row in rows:
        n = "-" if row.n is None else str(row.n)
        radius = "-" if row.reach is None else f"{row.reach:.2f}"
        line = f"{row.name:<{name_width}}{n:>2}{radius:>11}  {row.tool:<{tool_width}}{row.axes:<6}"
        if row.problem is not None:
            line += f"does not load: {row.problem}"
        elif row.warnings:
            it = "it" if row.warnings == 1 else "them"
            count = f"{row.warnings} URDF warning{'s' if row.warnings > 1 else ''}"
            line += f"{count} (nnac info {row.name} shows {it})"
        lines.append(line.rstrip())
    presets = ", ".join(catalog.preset_names())
    lines.append(
        f"presets (start posture and path picked by hand): {presets}; the other arms' are chosen "
        "from the URDF. nnac info NAME describes one arm."
    )
    return lines


def _reason(error: NnacError) -> str:
    """The error's message without the file it names, up to its first ';', cut to REASON_LENGTH."""
    text = str(error)
    path = getattr(error, "path", None)
    if path is not None:
        text = text.removeprefix(f"{path}: ")
    text = text.split("; ")[0]
    return text if len(text) <= REASON_LENGTH else text[: REASON_LENGTH - 1] + "…"
