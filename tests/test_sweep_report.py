"""The sweep's figure: readable tick labels for any swept values (paths of arms, many seeds) and
plain numbers on its logarithmic axis."""

from __future__ import annotations

from pathlib import Path

import pytest

from nnac.exceptions import ConfigurationError
from nnac.output import plots
from nnac.sweep.report import LABEL_CHARS, MAX_LABELS, rms_window, tick_labels, write_figure


def test_values_that_are_short_are_their_own_labels():
    assert tick_labels(["0", "1.5", "cartesian", "xyz"]) == ["0", "1.5", "cartesian", "xyz"]


def test_a_path_shows_as_few_of_its_last_parts_as_tell_the_paths_apart():
    assert tick_labels(["/opt/arms/ur5.urdf", "/home/me/panda.urdf"]) == ["ur5.urdf", "panda.urdf"]
    assert tick_labels(["/x/a/robot.urdf", "/x/b/robot.urdf"]) == ["a/robot.urdf", "b/robot.urdf"]
    assert tick_labels([r"C:\arms\ur5.urdf", r"C:\arms\z1.urdf"]) == ["ur5.urdf", "z1.urdf"]
    assert tick_labels(["/data/run-a/", "/data/run-b/"]) == ["run-a", "run-b"]


def test_a_long_label_keeps_its_start_and_end_and_labels_stay_distinct():
    values = ["/r/ur3_joint_limited_robot.urdf", "/r/ur10_joint_limited_robot.urdf"]
    labels = tick_labels(values)
    assert all(len(label) == LABEL_CHARS and "…" in label for label in labels)
    assert labels[0].startswith("ur3_") and labels[1].startswith("ur10_")
    assert all(label.endswith("_robot.urdf") for label in labels)
    assert len(set(labels)) == 2


def test_labels_that_would_still_read_the_same_are_numbered():
    same_ends = ["a" * 40 + "1" + "b" * 40, "a" * 40 + "2" + "b" * 40]
    labels = tick_labels(same_ends)
    assert labels[0].startswith("1. ") and labels[1].startswith("2. ")


@pytest.fixture
def drawn(monkeypatch):
    """The figures write_figure makes, kept instead of saved."""
    figures = []
    monkeypatch.setattr(plots, "save_figure", lambda figure, path: figures.append(figure))
    return figures


def _labels(ax) -> list[str]:
    return [tick.get_text() for tick in ax.get_xticklabels() if tick.get_text()]


def test_the_figure_labels_each_value_of_a_key_once_and_at_most_max_labels(drawn, tmp_path):
    arms = [f"/robots/arm{i}/urdf/arm{i}_description_robot.urdf" for i in range(12)]
    rows = [{"robot.urdf": arm, "controller.seed": seed, "rms_error_last_5s_m": 0.001 * (seed + 1)}
            for arm in arms for seed in range(100)]  # fmt: skip
    write_figure(tmp_path / "figure.png", ("robot.urdf", "controller.seed"), rows)
    by_arm, by_seed = drawn[0].axes
    assert _labels(by_arm) == tick_labels(sorted(arms))  # every arm, shortened, in order
    seeds = _labels(by_seed)
    assert len(seeds) <= MAX_LABELS and seeds[:2] == ["0", "3"]  # every third of 100
    assert by_arm.get_xlabel() == "robot.urdf" and by_seed.get_xlabel() == "controller.seed"


def test_the_error_axis_reads_plain_numbers_within_a_decade(drawn, tmp_path):
    rows = [{"controller.seed": seed, "rms_error_last_5s_m": (3.5 + 0.1 * seed) * 1e-3}
            for seed in range(30)]  # fmt: skip
    write_figure(tmp_path / "figure.png", ("controller.seed",), rows)
    (ax,) = drawn[0].axes
    axis = ax.yaxis
    shown = set(axis.get_minor_formatter().format_ticks(axis.get_minorticklocs()))
    shown |= set(axis.get_major_formatter().format_ticks(axis.get_majorticklocs()))
    assert {"4", "5", "6"} <= shown  # not 4×10⁰
    assert not any("10^" in text or "times" in text for text in shown)


def _error_labels(ax) -> list[str]:
    axis = ax.yaxis
    low, high = ax.get_ylim()
    ticks = sorted(list(axis.get_majorticklocs()) + list(axis.get_minorticklocs()))
    shown = axis.get_major_formatter().format_ticks([t for t in ticks if low <= t <= high])
    return [text for text in shown if text]


def test_the_error_axis_labels_the_2s_and_5s_within_two_decades(drawn, tmp_path):
    # 1.5 to 60.5 mm: between one and two decades
    rows = [
        {"controller.seed": seed, "rms_error_last_5s_m": (1.5 + seed) * 1e-3} for seed in range(60)
    ]
    write_figure(tmp_path / "figure.png", ("controller.seed",), rows)
    assert _error_labels(drawn[0].axes[0]) == ["2", "5", "10", "20", "50"]


def test_one_error_for_every_case_still_spans_a_readable_range(drawn, tmp_path):
    rows = [{"controller.seed": seed, "rms_error_last_5s_m": 4e-3} for seed in range(3)]
    write_figure(tmp_path / "figure.png", ("controller.seed",), rows)
    low, high = drawn[0].axes[0].get_ylim()
    assert low < 4.0 / 1.4 and high > 4.0 * 1.4
    assert "4" in _error_labels(drawn[0].axes[0])


def test_a_figure_needs_a_key_and_a_row(tmp_path):
    with pytest.raises(
        ConfigurationError, match="figure: needs at least one swept key and one row"
    ):
        write_figure(tmp_path / "figure.png", (), [{"rms_error_last_5s_m": 1e-3}])
    with pytest.raises(ConfigurationError, match="figure: needs at least one"):
        write_figure(tmp_path / "figure.png", ("controller.seed",), [])


def test_an_empty_value_gets_a_visible_label():
    assert tick_labels(["", "a"]) == ['""', "a"]


def test_a_sweep_with_no_finite_error_still_draws_its_figure(tmp_path):
    rows = [{"controller.seed": seed, "rms_error_last_5s_m": ""} for seed in range(3)]
    write_figure(tmp_path / "figure.png", ("controller.seed",), rows)
    assert Path(tmp_path / "figure.png").stat().st_size > 5_000


def test_the_rms_window_is_named_from_the_cases_durations():
    """The sweep's tables and figure say over which window the RMS was taken: the last 5 s, the
    whole of runs no longer than that, or both where the cases differ."""
    assert rms_window([20.0, 20.0]) == "last 5 s"
    assert rms_window([3.0]) == "whole 3 s run"
    assert rms_window([3.0, 20.0]) == "last 5 s, or the whole run where shorter"
