"""A sweep's results: ``results.csv`` (one row per case), ``summary.md`` and ``figure.png``.

The CSV is rewritten whole (atomically) as rows arrive, at most once a second, and at the end, so
that a sweep stopped at any moment leaves its finished cases on disk and a rerun can skip them
(:mod:`nnac.sweep.resume` reads it back).
"""

from __future__ import annotations

import csv
import math
import re
from collections import Counter
from pathlib import Path

import numpy as np

from nnac.atomic import AtomicFile
from nnac.exceptions import ConfigurationError
from nnac.sim.log import window_words
from nnac.sweep.case import FIGURES

#: The results table's columns besides the swept keys.
LEADING = ("case", "case_key")
TRAILING = (*FIGURES, "message", "warnings", "wall_time_s")
RMS = "rms_error_last_5s_m"
#: The figure's tick labels are cut to this many characters (their start and end, about "…"),
#: before any numbering that tells equal ones apart.
LABEL_CHARS = 24
#: A swept key with more values than this labels every k-th, so that the labels do not overlap.
MAX_LABELS = 40
#: The figure's widest [inches]: a key with many values widens it up to this.
MAX_WIDTH = 16.0


def columns(keys: tuple[str, ...]) -> list[str]:
    """The CSV's header for a sweep over ``keys``."""
    return [*LEADING, *keys, *TRAILING]


def write_rows(path: Path, keys: tuple[str, ...], rows: list[dict]) -> None:
    """Write ``rows`` (sorted by case) as ``results.csv``, atomically."""
    header = columns(keys)
    with AtomicFile(path, "w", encoding="utf-8") as handle:
        writer = csv.DictWriter(
            handle, fieldnames=header, extrasaction="ignore", lineterminator="\n"
        )
        writer.writeheader()
        for row in sorted(rows, key=lambda r: int(r["case"])):
            writer.writerow({key: cell(row.get(key)) for key in header})


def cell(value) -> str:
    """``value`` as results.csv writes it."""
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)  # every digit: a rerun elsewhere compares exactly
    if isinstance(value, (list, tuple)):
        return " ".join(str(v) for v in value)
    return str(value)


def _number(value) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def rms_window(durations) -> str:
    """The words for the window the cases' RMS errors are over, from their durations [s]: "last
    5 s" (:func:`nnac.sim.log.window_words`), "whole 3 s run", or both where they differ."""
    words = {window_words(float(duration)) for duration in durations}
    if len(words) == 1:
        return words.pop()
    return "last 5 s, or the whole run where shorter"


def write_summary(path: Path, keys: tuple[str, ...], rows: list[dict], total: int,
                  window: str = "last 5 s") -> None:  # fmt: skip
    """``summary.md``: the cases by status, and per swept value the RMS error's median and max
    (over ``window``, :func:`rms_window`'s words)."""
    statuses = Counter(row.get("status") or "not run" for row in rows)
    lines = [f"# Sweep: {len(rows)} of {total} cases finished", "",
             "| status | cases |", "|---|---|"]  # fmt: skip
    lines += [f"| {status} | {count} |" for status, count in sorted(statuses.items())]
    for key in keys:
        lines += ["", f"## {key}", "",
                  f"| value | cases | complete | median RMS, {window} [mm] | max RMS [mm] |",
                  "|---|---|---|---|---|"]  # fmt: skip
        for value in sorted({str(row.get(key)) for row in rows}, key=_order):
            group = [row for row in rows if str(row.get(key)) == value]
            rms = np.array([_number(row.get(RMS)) for row in group]) * 1e3
            finite = rms[np.isfinite(rms)]
            complete = sum(row.get("status") == "complete" for row in group)
            median = f"{np.median(finite):.3g}" if finite.size else "—"
            peak = f"{finite.max():.3g}" if finite.size else "—"
            lines.append(f"| {value} | {len(group)} | {complete} | {median} | {peak} |")
    failed = [row for row in rows if row.get("status") not in ("complete", "degraded")]
    if failed:
        lines += ["", "## Cases that did not run to the end", ""]
        lines += [f"- case {row['case']}: {row.get('status')}: {row.get('message', '')}"[:400]
                  for row in sorted(failed, key=lambda r: int(r["case"]))]  # fmt: skip
    with AtomicFile(path, "w", encoding="utf-8") as handle:
        handle.write("\n".join(lines) + "\n")


def _order(text: str):
    number = _number(text)
    return (0, number, "") if math.isfinite(number) else (1, 0.0, text)


def load_figure_modules():
    """Import what :func:`write_figure` needs (matplotlib: about 0.4 s) and return its
    ``Figure`` and :func:`nnac.output.plots.save_figure`. A sweep calls it ahead, in a thread, once a
    worker has no case left, on the core that worker leaves free."""
    # matplotlib here, not at the top: a local cluster's worker processes import the main module
    # (which imports this one) as they start, and would each load matplotlib for nothing.
    import matplotlib.backends.backend_agg  # noqa: F401  (savefig's canvas)
    from matplotlib.figure import Figure

    from nnac.output.plots import save_figure

    return Figure, save_figure


def write_figure(path: Path, keys: tuple[str, ...], rows: list[dict],
                 window: str = "last 5 s") -> Path:  # fmt: skip
    """``figure.png``: the RMS error (over ``window``, :func:`rms_window`'s words) of every case
    against each swept key's values, one row of axes
    per key (wider for more values, up to :data:`MAX_WIDTH`), each value labelled as
    :func:`tick_labels` shortens it, at most :data:`MAX_LABELS` labels per key.

    Raises:
        ConfigurationError: no key or no row to draw.
    """
    if not keys or not rows:
        raise ConfigurationError("figure", "needs at least one swept key and one row")
    Figure, save_figure = load_figure_modules()
    groups = {key: sorted({str(row.get(key)) for row in rows}, key=_order) for key in keys}
    most = max(len(values) for values in groups.values())
    figure = Figure(figsize=(min(max(6.0, 2.0 + 0.3 * most), MAX_WIDTH), 0.4 + 3.4 * len(keys)))
    axes = np.atleast_1d(figure.subplots(len(keys), 1))
    for ax, key in zip(axes, keys):
        values = groups[key]
        for position, value in enumerate(values):
            rms = [_number(row.get(RMS)) * 1e3 for row in rows if str(row.get(key)) == value]
            rms = [r for r in rms if math.isfinite(r) and r > 0]
            jitter = np.linspace(-0.15, 0.15, len(rms)) if len(rms) > 1 else np.zeros(len(rms))
            ax.semilogy(position + jitter, rms, "o", ms=3, alpha=0.6, color="tab:blue")
            if rms:
                ax.hlines(np.median(rms), position - 0.3, position + 0.3, color="k", lw=1.5)
        every = -(-len(values) // MAX_LABELS)
        shown = range(0, len(values), every)
        labels = tick_labels(values)
        ax.set_xticks(list(shown), [labels[i] for i in shown], rotation=30, ha="right", fontsize=8)
        ax.set_xlim(-0.6, len(values) - 0.4)
        _error_axis(ax)
        ax.set_xlabel(key)
        ax.set_ylabel(f"RMS error, {window} [mm]")
        ax.grid(alpha=0.3, which="both")
    figure.suptitle("Each case (dots) and the median (bar) per swept value")
    return save_figure(figure, path)


def _error_axis(ax) -> None:
    """Plain numbers on the logarithmic RMS axis (0.1, 4, 20; not 4×10⁰): within a decade every
    tick labelled, within two the 2s and 5s too; a range of one value widened to show it."""
    from matplotlib.ticker import FuncFormatter

    low, high = ax.get_ylim()
    if high < 1.5 * low:  # every case the same error, or a single case
        ax.set_ylim(low / 1.5, high * 1.5)
        low, high = ax.get_ylim()
    digits = set(range(1, 10)) if high < 10 * low else {1, 2, 5} if high < 100 * low else {1}

    def label(value: float, _) -> str:
        if not value > 0:
            return ""
        leading = round(value / 10 ** math.floor(math.log10(value) + 1e-9))
        return f"{value:g}" if leading in digits else ""

    ax.yaxis.set_major_formatter(FuncFormatter(label))
    ax.yaxis.set_minor_formatter(FuncFormatter(label))


def tick_labels(values: list[str]) -> list[str]:
    """Short labels that tell distinct ``values`` apart on an axis.

    A path shows as few of its last parts as tell the values apart (``ur5_robot.urdf``, or
    ``a/robot.urdf`` and ``b/robot.urdf``); a label longer than :data:`LABEL_CHARS` keeps its start
    and its end about a "…". Should two labels still read the same, each is prefixed with its
    position (from 1).
    """
    values = [value if value else '""' for value in values]  # an empty value, seen
    parts = [[part for part in re.split(r"[/\\]", value) if part] or [value] for value in values]
    labels = list(values)
    for depth in range(1, max((len(p) for p in parts), default=0) + 1):
        labels = ["/".join(p[-depth:]) for p in parts]
        if len(set(labels)) == len(labels):
            break
    head = (LABEL_CHARS - 1) // 2
    tail = LABEL_CHARS - 1 - head
    labels = [
        text if len(text) <= LABEL_CHARS else f"{text[:head]}…{text[-tail:]}" for text in labels
    ]
    if len(set(labels)) < len(labels):
        labels = [f"{position}. {text}" for position, text in enumerate(labels, start=1)]
    return labels
