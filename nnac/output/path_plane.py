"""The plane a figure of a tool path is drawn in: the desired path's own plane.

A spatial ("xyz") task's path is drawn in its best-fit plane, found from the singular values
σ₁ ≥ σ₂ ≥ σ₃ of the centred desired positions (each σ is √N times the RMS spread along its
direction). What the figure shows follows from them:

- a planar path (σ₃ ≤ :data:`FLATNESS` · σ₂, a circle in any plane): its plane, v the plane's
  steepest upward direction and u horizontal (or, for a level plane, seen from above: u along x,
  v along y);
- a line (σ₂ ≤ :data:`FLATNESS` · σ₁): the vertical plane that holds it (for a vertical line, the
  one through the base too);
- a point (RMS spread ≤ :data:`STILL`) or a path that fills space: a 3-D view.

A task of one or two axes (the planar arm's ``xz``) is drawn in its task axes as it always was.
Coordinates in the plane are the world positions' components along u and v (``p · u``, ``p · v``)
[m], not centred: where u is a world axis the numbers are that axis's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nnac.exceptions import ShapeError

FLATNESS = 1e-3
"""A direction of the desired path counts as absent when its singular value is at most this
fraction of the next larger one: σ₃ ≤ FLATNESS · σ₂ makes the path planar (its RMS distance from
the plane under 0.1 % of its spread across the plane), σ₂ ≤ FLATNESS · σ₁ makes it a line."""

STILL = 1e-6
"""The RMS distance of the desired positions from their mean [m] at or below which the path is a
point (the target held still)."""

LEVEL = 1e-3
"""A plane whose normal leans from the vertical by at most this much (the sine of the angle) is
level: drawn from above, u along x and v along y, rather than with v up its (barely defined)
slope."""

_SNAP = 1e-9  # components of u, v smaller than this are rounding: set to zero
_WORLD = "xyz"
_ROWS = {"x": 0, "y": 1, "z": 2}
_UP = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class PathView:
    """How a figure shows a path: a plane (u rightwards, v upwards) or a 3-D view.

    Attributes:
        shape: What the desired path is: ``"task axes"`` (a task of one or two axes, drawn in
            them), ``"planar"``, ``"line"``, ``"point"`` or ``"spatial"``.
        basis: The plane's unit vectors u (row 0, drawn rightwards) and v (row 1, upwards) in world
            coordinates, shape (2, 3); None for a 3-D view.
    """

    shape: str
    basis: np.ndarray | None

    @property
    def three_d(self) -> bool:
        """Whether the figure is a 3-D view (no plane to draw the path in)."""
        return self.basis is None

    def project(self, points: np.ndarray) -> np.ndarray:
        """World points [m], (N, 3), as plane coordinates (p · u, p · v) [m], (N, 2).

        Only the world components that u or v has are read, so a value that is not finite in an
        axis the plane does not use leaves the coordinates alone (as selecting columns would).
        """
        points = np.asarray(points, dtype=float)
        if self.basis is None:
            return points
        columns = []
        for direction in self.basis:
            used = np.flatnonzero(direction)
            columns.append(points[:, used] @ direction[used])
        return np.stack(columns, axis=1)

    def labels(self) -> tuple[str, ...]:
        """Axis labels: "x [m]" for a world axis, else "u = (uₓ, u_y, u_z) [m]"; x, y, z in 3-D."""
        if self.basis is None:
            return tuple(f"{axis} [m]" for axis in _WORLD)
        return tuple(_label(name, vector) for name, vector in zip("uv", self.basis))

    def uses_only(self, axes: str) -> bool:
        """Whether the view needs no world axis but ``axes`` (so a path in those can be drawn)."""
        if self.basis is None:
            return set(axes) >= set(_WORLD)
        used = np.flatnonzero(np.any(self.basis != 0.0, axis=0))
        return all(_WORLD[k] in axes for k in used)


def task_positions(values: np.ndarray, axes: str) -> np.ndarray:
    """A log's task rows as world positions [m], (N, 3): the position rows (the first ``len(axes)``
    columns of ``values``, (N, m), in the order of ``axes``) put in x, y, z; axes that are not
    task axes are zero. Rows after the position rows (a pose task's orientation) are ignored.

    Raises:
        ShapeError: ``values`` is not two-dimensional with at least ``len(axes)`` columns.
    """
    values = np.asarray(values, dtype=float)
    if values.ndim != 2 or values.shape[1] < len(axes):
        raise ShapeError("task positions", (values.shape[0], len(axes)), values.shape)
    world = np.zeros((values.shape[0], 3))
    for column, axis in enumerate(axes):
        world[:, _ROWS[axis]] = values[:, column]
    return world


def path_view(desired: np.ndarray, axes: str) -> PathView:
    """The view a figure of a run draws in, from its desired task rows ``desired``, (N, m).

    A task of three axes is drawn in its desired path's own plane (:func:`fit_view`); a task of
    one or two axes in its task axes (:func:`task_axes_view`).
    """
    if len(axes) >= 3:
        return fit_view(task_positions(desired, axes))
    return task_axes_view(axes)


def task_axes_view(axes: str) -> PathView:
    """The world plane of a task of one or two axes: those axes, in their order (``zx``: z
    rightwards); one axis with z upwards (with x upwards for a ``z`` task)."""
    if len(axes) >= 2:
        first, second = axes[0], axes[1]
    else:
        first, second = axes[0], "z" if axes[0] != "z" else "x"
    basis = np.zeros((2, 3))
    basis[0, _ROWS[first]] = basis[1, _ROWS[second]] = 1.0
    return PathView("task axes", basis)


def fit_view(positions: np.ndarray) -> PathView:
    """The view of a path of world positions [m], (N, 3): its best-fit plane, the vertical plane
    that holds a line, or 3-D for a point or a path that fills space (see the module docstring).

    Rows that are not finite are left out; a path of none is a point.

    Raises:
        ShapeError: ``positions`` is not (N, 3).
    """
    positions = np.asarray(positions, dtype=float)
    if positions.ndim != 2 or positions.shape[1] != 3:
        raise ShapeError("path positions", (positions.shape[0], 3), positions.shape)
    positions = positions[np.all(np.isfinite(positions), axis=1)]
    if positions.shape[0] == 0:
        return PathView("point", None)
    centred = positions - positions.mean(axis=0)
    _, spread, directions = np.linalg.svd(centred, full_matrices=False)
    spread = np.concatenate([spread, np.zeros(3 - spread.size)])  # of fewer than three rows
    if spread[0] / np.sqrt(positions.shape[0]) <= STILL:
        return PathView("point", None)
    if spread[1] <= FLATNESS * spread[0]:
        return PathView("line", _line_plane(directions[0], positions.mean(axis=0)))
    if spread[2] <= FLATNESS * spread[1]:  # past a line: three rows at least, three directions
        return PathView("planar", _plane_of_normal(directions[2]))
    return PathView("spatial", None)


def _plane_of_normal(normal: np.ndarray) -> np.ndarray:
    """u, v of the plane with this normal, (2, 3): v up the slope and u horizontal with its
    largest component positive; a level plane seen from above (u along x, v along y)."""
    normal = normal / np.linalg.norm(normal)
    if np.hypot(normal[0], normal[1]) <= LEVEL:
        normal = normal if normal[2] > 0 else -normal
        u = _unit(np.array([1.0, 0.0, 0.0]) - normal[0] * normal)
        return np.stack([u, _unit(np.cross(normal, u))])
    v = _unit(_UP - normal[2] * normal)  # the steepest way up the plane: a positive z
    u = _positive(_unit(np.cross(v, normal)))  # horizontal
    return np.stack([u, v])


def _line_plane(direction: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """u, v of the vertical plane holding a line of this direction through ``centre`` [m], (2, 3):
    v up, u the line's horizontal direction; for a vertical line, the direction from the base
    (the world origin) to the line, or x when the line goes through the base."""
    horizontal = np.array([direction[0], direction[1], 0.0])
    if np.linalg.norm(horizontal) <= LEVEL * np.linalg.norm(direction):
        horizontal = np.array([centre[0], centre[1], 0.0])
        if np.linalg.norm(horizontal) <= STILL:
            horizontal = np.array([1.0, 0.0, 0.0])
    return np.stack([_positive(_unit(horizontal)), _UP.copy()])


def _unit(vector: np.ndarray) -> np.ndarray:
    """``vector`` scaled to length 1 with its rounding-sized components zeroed."""
    vector = vector / np.linalg.norm(vector)
    vector[np.abs(vector) < _SNAP] = 0.0
    return vector / np.linalg.norm(vector)


def _positive(vector: np.ndarray) -> np.ndarray:
    """``vector`` or its opposite: the one whose largest component (the first of equals) is > 0."""
    largest = int(np.argmax(np.round(np.abs(vector), 9)))
    return vector if vector[largest] > 0 else -vector


def _label(name: str, vector: np.ndarray) -> str:
    """The label of a plane axis: ``y [m]`` (``−y [m]``) for a world axis, else its components,
    ``u = (0.71, −0.71, 0.00) [m]``."""
    axes = np.flatnonzero(vector)
    if axes.size == 1:
        sign = "" if vector[axes[0]] > 0 else "−"
        return f"{sign}{_WORLD[axes[0]]} [m]"
    parts = ", ".join(f"{component + 0.0:.2f}" for component in np.round(vector, 2))
    return f"{name} = ({parts.replace('-', '−')}) [m]"
