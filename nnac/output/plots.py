"""The paper's figures from a log: tool path (fig. 1), the arm's configurations (fig. 2), the error.

Figures are drawn on :class:`matplotlib.figure.Figure` objects and written as PNG files: no pyplot,
no display, and the user's matplotlib backend is left as it was.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np
import pinocchio as pin
from matplotlib.figure import Figure

from nnac.atomic import AtomicFile
from nnac.checks import checked_path
from nnac.exceptions import ConfigurationError, NnacError
from nnac.model.robot import Robot
from nnac.output.path_plane import PathView, path_view, task_positions
from nnac.sim.log import SimulationLog, window_words
from nnac.tasks.criteria import from_dict

_VIEW_NOTES = {
    "planar": "in the path's plane",
    "line": "in the line's vertical plane",
    "point": "3-D: the target holds still",
    "spatial": "3-D: the path is not planar",
}


def plot_tool_path(log: SimulationLog, path: str | Path, title: str | None = None) -> Path:
    """Desired and actual tool path in its plane (the paper's fig. 1). Returns the file.

    See :func:`draw_tool_path` for the plane.
    """
    return save_figure(draw_tool_path(log, title), path)


def draw_tool_path(log: SimulationLog, title: str | None = None) -> Figure:
    """The figure of :func:`plot_tool_path`: desired (dashed) and actual tool positions [m].

    A task of two axes is drawn in them (the planar arm's x, z); a spatial task in its desired
    path's own plane, or in 3-D where the path has none (:func:`nnac.output.path_plane.path_view`), the
    title saying which; a pose task's orientation rows are left out. A task of one axis is drawn
    against time.
    """
    axes = log.metadata.get("axes", "xz")
    if len(axes) == 1:
        return _draw_tool_coordinate(log, axes, title)
    view = path_view(log.xd, axes)
    desired = view.project(task_positions(log.xd, axes))
    tool = view.project(task_positions(log.x, axes))
    figure, ax = _view_figure(view, 5.5, 5)
    ax.plot(*desired.T, "k--", lw=1.2, label="desired")
    ax.plot(*tool.T, color="tab:blue", lw=1.0, label="tool")
    ax.plot(*tool[:1].T, "o", color="tab:green", label="start")
    _label_axes(ax, view)
    ax.legend(loc="best")
    note = f" ({_VIEW_NOTES[view.shape]})" if view.shape in _VIEW_NOTES else ""
    ax.set_title(title or f"Tool path, {log.metadata.get('robot', '')}{note}")
    ax.grid(alpha=0.3)
    return figure


def _draw_tool_coordinate(log: SimulationLog, axis: str, title: str | None) -> Figure:
    """A task of one axis: its desired and actual coordinate [m] against time [s]."""
    figure, ax = _figure(7, 3.5)
    ax.plot(log.t, log.xd[:, 0], "k--", lw=1.2, label="desired")
    ax.plot(log.t, log.x[:, 0], color="tab:blue", lw=1.0, label="tool")
    ax.plot(log.t[:1], log.x[:1, 0], "o", color="tab:green", label="start")
    ax.set_xlabel("t [s]")
    ax.set_ylabel(f"{axis} [m]")
    ax.legend(loc="best")
    ax.set_title(title or f"Tool position, {log.metadata.get('robot', '')}")
    ax.grid(alpha=0.3)
    return figure


def joint_points(robot: Robot, q: np.ndarray) -> np.ndarray:
    """World positions of the base, every joint origin and the tool frame [m], shape (n + 2, 3)."""
    model, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(model, data, q)
    points = [np.zeros(3)] + [data.oMi[k].translation.copy() for k in range(1, model.njoints)]
    points.append(data.oMf[robot.tool_frame_id].translation.copy())
    return np.array(points)


def plot_configurations(
    log: SimulationLog, robot: Robot, path: str | Path, every: float = 0.5, title: str | None = None
) -> Path:
    """The arm drawn every ``every`` seconds over the run (the paper's fig. 2). Returns the file.

    See :func:`draw_configurations` for the plane.
    """
    return save_figure(draw_configurations(log, robot, every, title), path)


def draw_configurations(
    log: SimulationLog, robot: Robot, every: float = 0.5, title: str | None = None
) -> Figure:
    """The figure of :func:`plot_configurations`: the arm's base, joints and tool [m] every
    ``every`` seconds [s], over the desired path (dashed).

    Drawn in the plane of :func:`draw_tool_path` (the task axes, or a spatial task's path plane:
    the arm projected on it), or in 3-D where that figure is.
    """
    view = path_view(log.xd, robot.axes)
    stride = max(1, round(every / max(log.t[1] - log.t[0], 1e-12))) if log.t.size > 1 else 1
    rows = np.arange(0, log.t.size, stride)
    colours = matplotlib.colormaps["viridis"](np.linspace(0, 1, rows.size))
    figure, ax = _view_figure(view, 5.5, 5)
    for colour, k in zip(colours, rows):
        points = view.project(joint_points(robot, log.q[k]))
        ax.plot(*points.T, "-o", color=colour, lw=0.8, ms=2, alpha=0.8)
    if view.uses_only(robot.axes):  # not for a task of one axis: its path has no second row
        desired = view.project(task_positions(log.xd, robot.axes))
        ax.plot(*desired.T, "k--", lw=1.0, label="desired path")
        ax.legend(loc="best")
    _label_axes(ax, view)
    ax.set_title(title or f"Configurations every {every:g} s (dark: start, light: end)")
    ax.grid(alpha=0.3)
    return figure


def _view_figure(view: PathView, width: float, height: float):
    """A figure [in] and its axes: plain for a plane, 3-D for a view without one."""
    if not view.three_d:
        return _figure(width, height)
    figure = Figure(figsize=(width, height))
    return figure, figure.add_subplot(projection="3d")


def _label_axes(ax, view: PathView) -> None:
    """Axis labels from the view, and equal scales on every axis."""
    labels = view.labels()
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    if view.three_d:
        ax.set_zlabel(labels[2])
        ax.set_aspect("equal")
    else:
        ax.set_aspect("equal", adjustable="datalim")


def plot_tracking_error(log: SimulationLog, path: str | Path, title: str | None = None) -> Path:
    """‖x − x_d‖ against time, on a log scale [m]. Returns the file."""
    figure, ax = _figure(7, 3.5)
    error = np.linalg.norm(log.e, axis=1)
    ax.semilogy(log.t, np.maximum(error, 1e-9), lw=0.8)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("‖x − x_d‖ [m]")
    window = window_words(log.duration)  # "last 5 s", or the whole of a shorter run
    ax.set_title(title or f"Tracking error (RMS over the {window}: {log.rms_error() * 1e3:.2f} mm)")
    ax.grid(alpha=0.3, which="both")
    if log.e_orientation is not None:  # a pose task: the orientation error on a second axis
        turn = ax.twinx()
        angle = np.degrees(np.linalg.norm(log.e_orientation, axis=1))
        turn.semilogy(log.t, np.maximum(angle, 1e-7), lw=0.8, color="tab:orange")
        turn.set_ylabel("orientation error [°]", color="tab:orange")
        ax.set_title(title or (
            f"Tracking error (RMS over the {window}: {log.rms_error() * 1e3:.2f} mm, "
            f"{np.degrees(log.rms_orientation_error()):.3f}°)"
        ))  # fmt: skip
    return save_figure(figure, path)


def _figure(width: float, height: float):
    figure = Figure(figsize=(width, height))
    return figure, figure.subplots()


def save_figure(figure: Figure, path: str | Path) -> Path:
    """Write ``figure`` to ``path`` (its suffix the format) atomically; returns the path."""
    path = checked_path(path, "figure path")
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.tight_layout()
    with AtomicFile(path, "wb") as handle:  # a kill mid-write leaves no torn figure
        figure.savefig(handle, dpi=120, format=path.suffix.lstrip(".") or "png")
    return path


def plot_h(
    log: SimulationLog, path: str | Path, until: float = 20.0, title: str | None = None
) -> Path:
    """The augmented variable h(t) = Nᵀ∇Ω over the first ``until`` seconds (the paper's fig. 5).

    Raises:
        ConfigurationError: for a log without h (not a strategy-2 run).
    """
    if log.h is None:
        raise ConfigurationError("log", "has no h: it is not a strategy-2 run")
    mask = log.t <= until + 1e-12
    figure, ax = _figure(7, 3.5)
    for i in range(log.h.shape[1]):
        ax.plot(
            log.t[mask], log.h[mask, i], lw=1.0, label=f"h{i + 1}" if log.h.shape[1] > 1 else "h"
        )
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("h = Nᵀ∇Ω")
    ax.legend(loc="best")
    ax.set_title(title or "The augmented variable h (driven to zero)")
    ax.grid(alpha=0.3)
    return save_figure(figure, path)


def plot_omega_comparison(
    with_optimisation: SimulationLog,
    without_optimisation: SimulationLog,
    path: str | Path,
    title: str | None = None,
) -> Path:
    """Ω(q) of both strategies on one plot, solid with and dashed without (the paper's fig. 6).

    Ω is the augmented run's criterion on both curves: the strategy-1 log's own Ω where it is of
    the same criterion, else that criterion evaluated along its joint positions.

    Raises:
        ConfigurationError: if the augmented log has no criterion, or it cannot be rebuilt for the
            other run (a user's own criterion: attach it to that log first,
            :meth:`~nnac.sim.log.SimulationLog.attach_criterion`).
    """
    if with_optimisation.omega is None:
        raise ConfigurationError("log", "the strategy-2 log has no criterion Ω")
    other = _criterion_of(with_optimisation, without_optimisation)
    figure, ax = _figure(7, 3.5)
    ax.plot(with_optimisation.t, with_optimisation.omega, "-", lw=1.2,
            label="with optimisation (strategy 2)")  # fmt: skip
    ax.plot(without_optimisation.t, other, "--", lw=1.2, label="without (strategy 1)")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("Ω(q)")
    ax.legend(loc="best")
    ax.set_title(title or "The criterion Ω for the two strategies")
    ax.grid(alpha=0.3)
    return save_figure(figure, path)


def _criterion_of(reference: SimulationLog, log: SimulationLog) -> np.ndarray:
    """The reference run's criterion along ``log``: its own Ω if of the same criterion."""
    wanted = reference.criterion_description
    if log.omega is not None and log.criterion_description == wanted:
        return log.omega
    try:
        criterion = from_dict(wanted or {})
    except NnacError as error:
        raise ConfigurationError(
            "log", f"cannot evaluate Ω along the strategy-1 run: {error}"
        ) from None
    return criterion.values(log.q)
