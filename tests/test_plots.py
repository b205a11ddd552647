"""The tool-path and configuration figures: drawn in the desired path's own plane (issue #25).

The figures are inspected through their Line2D data, not their pixels.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import load_robot

from nnac import NnacError
from nnac.exceptions import ShapeError
from nnac.output import plots
from nnac.output.path_plane import FLATNESS, fit_view, path_view, task_positions
from nnac.sim.log import SimulationLog
from nnac.trajectories import Circle

TIMES = np.linspace(0.0, 4.0, 401)  # [s]
CENTRE = np.array([0.4, 0.1, 0.5])  # [m], in the panda's reach
RADIUS = 0.15  # [m]


def synthetic_log(xd, robot, axes=None, x=None, metadata=None) -> SimulationLog:
    """A log of ``robot`` held at its start posture while x_d, (N, m), runs; x = x_d + a wobble."""
    q = np.tile(robot.start_posture, (TIMES.size, 1))
    x = xd + 0.004 * np.sin(7.0 * TIMES)[:, None] if x is None else x
    document = {"axes": axes or robot.axes, "robot": robot.name, **(metadata or {})}
    return SimulationLog(t=TIMES, q=q, qd=np.zeros_like(q), x=x, xd=xd, tau=np.zeros_like(q),
                         saturated=np.zeros(TIMES.size, bool), metadata=document)  # fmt: skip


def circle(u, v, centre=CENTRE, start=0.0) -> np.ndarray:
    """A circle of RADIUS about ``centre`` in the plane (u, v), sampled at TIMES [m], (N, 3)."""
    return Circle(centre, RADIUS, 4.0, u=u, v=v).sample(TIMES + start).position


def lines_of(figure) -> dict:
    """The figure's labelled lines by label."""
    return {line.get_label(): line for line in figure.axes[0].get_lines()}


def labels_of(figure) -> tuple[str, str]:
    return figure.axes[0].get_xlabel(), figure.axes[0].get_ylabel()


def span(line) -> tuple[float, float]:
    """The extent of a line's data along the figure's horizontal and vertical axes [m]."""
    return float(np.ptp(line.get_xdata())), float(np.ptp(line.get_ydata()))


@pytest.fixture
def panda():
    return load_robot("panda")


def test_an_xy_circle_on_a_spatial_arm_spans_its_diameter_both_ways(panda):
    xd = circle([1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    log = synthetic_log(xd, panda)
    tool_path = plots.draw_tool_path(log)
    desired = lines_of(tool_path)["desired"]
    assert span(desired) == pytest.approx((2 * RADIUS, 2 * RADIUS), rel=1e-3)
    np.testing.assert_array_equal(desired.get_xdata(), xd[:, 0])  # u is x and v is y: world values
    np.testing.assert_array_equal(desired.get_ydata(), xd[:, 1])
    np.testing.assert_array_equal(lines_of(tool_path)["tool"].get_ydata(), log.x[:, 1])
    assert labels_of(tool_path) == ("x [m]", "y [m]")
    assert "in the path's plane" in tool_path.axes[0].get_title()
    configurations = plots.draw_configurations(log, panda)
    assert span(lines_of(configurations)["desired path"]) == pytest.approx(
        (2 * RADIUS, 2 * RADIUS), rel=1e-3
    )
    assert labels_of(configurations) == ("x [m]", "y [m]")
    arm = configurations.axes[0].get_lines()[0]  # the first snapshot: seen from above
    points = plots.joint_points(panda, panda.start_posture)
    np.testing.assert_allclose(np.c_[arm.get_xdata(), arm.get_ydata()], points[:, :2])


@pytest.mark.parametrize("tilt", [30.0, 60.0, -45.0])
@pytest.mark.parametrize("heading", [0.0, 40.0, 135.0])
def test_a_tilted_circle_is_drawn_round_with_v_up_its_slope(panda, tilt, heading):
    """A circle in a plane tilted ``tilt`` [°] from level about a horizontal line at ``heading`` [°]
    from x: drawn at its true size (a round circle of RADIUS), u horizontal and v uphill."""
    h = np.radians(heading)
    along = np.array([np.cos(h), np.sin(h), 0.0])  # the horizontal line of the plane
    across = np.array([-np.sin(h), np.cos(h), 0.0])
    slope = np.cos(np.radians(tilt)) * across + np.sin(np.radians(tilt)) * np.array([0, 0, 1.0])
    log = synthetic_log(circle(along, slope), panda)
    view = path_view(log.xd, "xyz")
    assert view.shape == "planar"
    u, v = view.basis
    assert u[2] == 0.0 and v[2] > 0.0
    np.testing.assert_allclose(np.abs(u @ along), 1.0, atol=1e-9)
    np.testing.assert_allclose(np.abs(v @ slope), 1.0, atol=1e-9)
    for figure, label in ((plots.draw_tool_path(log), "desired"),
                          (plots.draw_configurations(log, panda), "desired path")):  # fmt: skip
        line = lines_of(figure)[label]
        drawn = np.c_[line.get_xdata(), line.get_ydata()]
        centre = np.array([CENTRE @ u, CENTRE @ v])
        np.testing.assert_allclose(np.linalg.norm(drawn - centre, axis=1), RADIUS, rtol=1e-9)
    assert plots.draw_tool_path(log).axes[0].get_ylabel().startswith("v = (")


def test_a_tilted_circles_labels_name_its_axes_in_world_terms(panda):
    tilt = np.radians(30.0)
    log = synthetic_log(circle([1.0, 0.0, 0.0], [0.0, np.cos(tilt), np.sin(tilt)]), panda)
    assert labels_of(plots.draw_tool_path(log)) == ("x [m]", "v = (0.00, 0.87, 0.50) [m]")


def test_the_plane_does_not_depend_on_where_the_circle_starts(panda):
    """A circle's two in-plane spreads are equal: its (u, v) come from the normal, not from SVD."""
    u, v = np.array([1.0, 1.0, 0.0]) / np.sqrt(2), np.array([-1.0, 1.0, 1.0]) / np.sqrt(3)
    bases = [fit_view(circle(u, v, start=start)).basis for start in (0.0, 0.37, 1.1, 2.9)]
    for basis in bases[1:]:
        np.testing.assert_allclose(basis, bases[0], atol=1e-12)


@pytest.mark.parametrize(
    ("u", "v", "labels"),
    [
        ([1.0, 0.0, 0.0], [0.0, 0.0, 1.0], ("x [m]", "z [m]")),  # vertical x–z: as before
        ([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], ("x [m]", "z [m]")),  # the same plane, other way round
        ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0], ("y [m]", "z [m]")),
        ([0.0, 1.0, 0.0], [1.0, 0.0, 0.0], ("x [m]", "y [m]")),  # level: seen from above
    ],
)
def test_a_circle_in_world_axes_is_drawn_in_them_x_before_y_and_z_up(panda, u, v, labels):
    log = synthetic_log(circle(u, v), panda)
    figure = plots.draw_tool_path(log)
    assert labels_of(figure) == labels
    first, second = ("xyz".index(label[0]) for label in labels)
    desired = lines_of(figure)["desired"]
    np.testing.assert_array_equal(desired.get_xdata(), log.xd[:, first])
    np.testing.assert_array_equal(desired.get_ydata(), log.xd[:, second])


@pytest.mark.parametrize("axes", ["xz", "zx"])
def test_a_planar_task_is_drawn_in_its_task_axes_as_before(planar3r, axes):
    """Two task axes: drawn in them, in their order, whatever the path (here a line along the
    second task axis: a fit of its plane would draw x rightwards for ``zx`` too)."""
    start = np.array([0.9, 0.4])
    xd = start + np.outer(TIMES / 4.0, [0.0, 0.3])  # along the second task axis only
    log = synthetic_log(xd, planar3r, axes=axes)
    figure = plots.draw_tool_path(log)
    assert labels_of(figure) == (f"{axes[0]} [m]", f"{axes[1]} [m]")
    assert figure.axes[0].get_title() == "Tool path, planar3r"
    lines = lines_of(figure)
    for label, values in (("desired", log.xd), ("tool", log.x)):
        np.testing.assert_array_equal(lines[label].get_xdata(), values[:, 0])
        np.testing.assert_array_equal(lines[label].get_ydata(), values[:, 1])
    if axes == "xz":
        configurations = plots.draw_configurations(log, planar3r)
        assert labels_of(configurations) == ("x [m]", "z [m]")
        arm = configurations.axes[0].get_lines()[0]
        points = plots.joint_points(planar3r, planar3r.start_posture)
        np.testing.assert_array_equal(arm.get_xdata(), points[:, 0])
        np.testing.assert_array_equal(arm.get_ydata(), points[:, 2])
        desired = lines_of(configurations)["desired path"]
        np.testing.assert_array_equal(desired.get_ydata(), log.xd[:, 1])


def test_a_path_that_fills_space_is_drawn_in_3d(panda):
    amplitudes, frequencies = np.array([0.15, 0.1, 0.12]), np.array([1.3, 2.1, 0.7])
    xd = CENTRE + amplitudes * np.sin(np.outer(TIMES, frequencies))
    log = synthetic_log(xd, panda)
    assert path_view(xd, "xyz").shape == "spatial"
    for figure, label in ((plots.draw_tool_path(log), "desired"),
                          (plots.draw_configurations(log, panda), "desired path")):  # fmt: skip
        ax = figure.axes[0]
        assert ax.name == "3d"
        assert (ax.get_xlabel(), ax.get_ylabel(), ax.get_zlabel()) == ("x [m]", "y [m]", "z [m]")
        np.testing.assert_array_equal(np.array(lines_of(figure)[label].get_data_3d()).T, xd)
    assert "3-D: the path is not planar" in plots.draw_tool_path(log).axes[0].get_title()


def test_the_planar_tolerance_separates_a_wobble_from_a_third_direction(panda):
    flat = circle([1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    wobble = np.outer(np.sin(3.0 * TIMES), [0.0, 0.0, 1.0])  # out of the plane, 1 m amplitude
    assert fit_view(flat + 0.1 * FLATNESS * RADIUS * wobble).shape == "planar"
    assert fit_view(flat + 10.0 * FLATNESS * RADIUS * wobble).shape == "spatial"
    # and its value: 10 µm off a 15 cm circle is flat on any figure, 7.5 mm off it is not
    assert fit_view(flat + 1e-5 * wobble).shape == "planar"
    assert fit_view(flat + 7.5e-3 * wobble).shape == "spatial"


def test_a_line_is_drawn_in_the_vertical_plane_that_holds_it(panda):
    xd = CENTRE + np.outer(TIMES / 4.0, [0.2, -0.2, 0.1])
    log = synthetic_log(xd, panda)
    view = path_view(xd, "xyz")
    assert view.shape == "line"
    np.testing.assert_allclose(view.basis, [[np.sqrt(0.5), -np.sqrt(0.5), 0.0], [0, 0, 1.0]])
    figure = plots.draw_tool_path(log)
    assert labels_of(figure) == ("u = (0.71, −0.71, 0.00) [m]", "z [m]")
    desired = lines_of(figure)["desired"]
    assert span(desired) == pytest.approx((np.hypot(0.2, 0.2), 0.1), rel=1e-9)  # its true length


def test_a_vertical_line_is_drawn_in_the_plane_through_the_base():
    up = np.outer(TIMES / 4.0, [0.0, 0.0, 0.3])
    np.testing.assert_allclose(
        fit_view(np.array([0.0, 0.3, 0.2]) + up).basis, [[0, 1.0, 0], [0, 0, 1.0]]
    )
    np.testing.assert_allclose(fit_view(up).basis, [[1.0, 0, 0], [0, 0, 1.0]])  # through the base


def test_a_target_held_still_is_drawn_in_3d(panda):
    log = synthetic_log(np.tile(CENTRE, (TIMES.size, 1)), panda)
    assert plots.draw_tool_path(log).axes[0].name == "3d"
    assert plots.draw_configurations(log, panda).axes[0].name == "3d"


def test_a_pose_tasks_orientation_rows_are_left_out(panda):
    position = circle([1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    turns = np.outer(np.sin(TIMES), [3.0, -2.0, 1.0])  # orientation error [rad]: not a position
    xd = np.c_[position, np.zeros_like(turns)]
    log = synthetic_log(xd, panda, x=np.c_[position, turns], metadata={"position_rows": 3})
    figure = plots.draw_tool_path(log)
    assert labels_of(figure) == ("x [m]", "y [m]")
    np.testing.assert_array_equal(lines_of(figure)["tool"].get_ydata(), position[:, 1])


def test_a_task_of_one_axis_is_drawn_against_time(tmp_path, planar3r):
    xd = 0.9 + 0.1 * TIMES[:, None]
    log = synthetic_log(xd, planar3r, axes="x")
    figure = plots.draw_tool_path(log)
    assert labels_of(figure) == ("t [s]", "x [m]")
    np.testing.assert_array_equal(lines_of(figure)["desired"].get_ydata(), xd[:, 0])
    assert plots.plot_tool_path(log, tmp_path / "tool_path.png").stat().st_size > 0


def test_the_files_are_written_from_the_figures(tmp_path, panda):
    log = synthetic_log(circle([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]), panda)
    for path in (plots.plot_tool_path(log, tmp_path / "tool_path.png"),
                 plots.plot_configurations(log, panda, tmp_path / "configurations.png")):  # fmt: skip
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_wrong_shapes_are_our_errors():
    with pytest.raises(ShapeError, match=r"path positions: expected shape \(4, 3\), got \(4, 2\)"):
        fit_view(np.zeros((4, 2)))
    with pytest.raises(NnacError, match=r"task positions: expected shape \(4, 3\), got \(4, 2\)"):
        task_positions(np.zeros((4, 2)), "xyz")


def test_rows_that_are_not_finite_are_left_out_of_the_fit():
    xd = circle([1.0, 0.0, 0.0], [0.0, 0.0, 1.0])
    xd[10] = np.nan
    np.testing.assert_array_equal(fit_view(xd).basis, [[1.0, 0, 0], [0, 0, 1.0]])
