"""The task's rows in words, and a per-row gain with each row's unit, for what nnac prints.

A pose task's rows are the tool's position along its axes, then three rows of orientation (a
rotation vector, rad) or two of the approach axis (an angle-like chart, rad): a gain on s has
N·s/m on a position row and N·m·s/rad on an orientation row, so one unit for all rows misleads.
"""

from __future__ import annotations

import numpy as np

#: How each kind of orientation rows is named, after the position rows.
TURN_ROWS = {"none": "", "full": ", orientation (3 rows)", "axis": ", approach axis (2 rows)"}


def task_rows(robot) -> str:
    """The rows of ``robot``'s task (a :class:`~nnac.model.robot.Robot`): "position 'xz'", or for a
    pose task "position 'xyz', orientation (3 rows)"."""
    return f"position {robot.axes!r}{TURN_ROWS[robot.orientation]}"


def per_row(values, position_rows: int, rows: int, units: tuple[str, str]) -> str:
    """``values`` (one for all rows, or one per row: (rows,)) with ``units[0]`` on the first
    ``position_rows`` rows and ``units[1]`` on the rest: "20 N·s/m" for a position task,
    "(40, 40, 40) N·s/m on position rows, (2, 2, 2) N·m·s/rad on orientation rows" for a pose task."""
    given = np.atleast_1d(np.asarray(values, dtype=float))
    if position_rows >= rows:
        return f"{_rounded(values)} {units[0]}"
    if given.size == 1:
        return f"{_rounded(given)} {units[0]} on position rows, {units[1]} on orientation rows"
    every = np.broadcast_to(given, (rows,))
    return (
        f"{_rounded(every[:position_rows])} {units[0]} on position rows, "
        f"{_rounded(every[position_rows:])} {units[1]} on orientation rows"
    )


def _rounded(value) -> str:
    values = np.atleast_1d(np.asarray(value, dtype=float))
    text = ", ".join(f"{v:.3g}" for v in values)
    return text if values.size == 1 else f"({text})"


#: K_v's units: on s in m/s (position rows), on s in rad/s (orientation rows).
KV_UNITS = ("N·s/m", "N·m·s/rad")

__all__ = ["KV_UNITS", "TURN_ROWS", "per_row", "task_rows"]
