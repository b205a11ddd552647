"""What ``nnac run`` prints of a finished run: a short aligned table a person reads, or with
``--json`` the summary as one JSON document a script parses.

The table's figures are the log's :meth:`~nnac.sim.log.SimulationLog.summary` (the one ``log.json``
keeps), in the units a person reads them in (mm, degrees), each with its window: a run shorter
than 5 s says that its RMS is over the whole run (``rms_window_s``), not "the last 5 s".
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from nnac.sim.log import SimulationLog, json_default, window_words


def printed_summary(log: SimulationLog, folder: Path | None = None) -> dict:
    """The run's summary as ``nnac run --json`` prints it: :meth:`SimulationLog.summary`, the one
    ``log.json`` keeps, and ``results``, the folder its files are in, where given."""
    summary = log.summary()
    if folder is not None:
        summary["results"] = str(folder)
    return summary


def json_document(summaries: dict[str, dict]) -> str:
    """The ``--json`` document: one run's summary itself, or with ``--strategy both`` an object
    keyed by strategy (``{"cartesian": {...}, "augmented": {...}}``); a NaN or an infinity is
    ``null`` (JSON has neither)."""
    document = next(iter(summaries.values())) if list(summaries) == ["run"] else summaries
    return json.dumps(_finite(document), indent=2, default=json_default, allow_nan=False)


def _finite(value):
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_finite(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def summary_table(log: SimulationLog, folder: Path | None = None, title: str = "run") -> str:
    """The run's figures as an aligned table of ``label  value`` lines, under a ``nnac: <title>:``
    line: status, RMS error (and a pose task's orientation) with its window, peak error, clipped
    steps, the steps whose h rows' torque yielded to the effort limits (α < 1, if any), Ω where
    the run has a criterion, the mean manipulability, the min clearance where there are obstacles,
    the wall time and the results folder."""
    summary = log.summary()
    rows = [("status", _status(summary))]
    window = window_words(log.duration)
    rms = summary["rms_error_last_5s_m"]
    rows.append(("RMS error", f"{_mm(rms)} mm over the {window}"))
    angle = summary.get("rms_orientation_error_last_5s_rad")
    if angle is not None:
        rows.append(("RMS orientation error", f"{_figure(np.degrees(angle))}° over the {window}"))
    rows.append(("peak error", f"{_mm(summary['peak_error_m'])} mm"))
    steps = max(summary["steps"], 1)
    clipped = summary["saturated_steps"]
    rows.append(
        ("clipped steps", f"{clipped} of {summary['steps']} ({100 * clipped / steps:.3g} %)")
    )
    if summary.get("h_torque_shared_steps"):
        shared = summary["h_torque_shared_steps"]
        share = f"{shared} of {summary['steps']} steps ({100 * shared / steps:.3g} %)"
        rows.append(("h torque yielded", f"{share}, to the effort limits"))
    if log.omega is not None:
        rows.append(("criterion", _omega(log, summary)))  # ASCII labels: aligned transliterated
    if "mean_manipulability" in summary:
        rows.append(
            ("mean manipulability", f"{summary['mean_manipulability']:.3g} (Yoshikawa's w)")
        )
    if "min_clearance_m" in summary:
        rows.append(("min clearance", _clearance(summary)))
    if "wall_time_s" in summary:
        wall = summary["wall_time_s"]
        per = f" ({wall / log.duration:.3g} s per simulated s)" if log.duration > 0 else ""
        rows.append(("wall time", f"{wall:.3g} s{per}"))
    if folder is not None:
        rows.append(("results", f"{folder}/"))
    width = max(len(label) for label, _ in rows) + 2
    return "\n".join([f"nnac: {title}:"] + [f"  {label:<{width}}{value}" for label, value in rows])


def _clearance(summary: dict) -> str:
    """``14.5 mm at t = 3.21 s ('panda_link5', 'obstacle 1')``: where the run came nearest."""
    text = f"{_mm(summary['min_clearance_m'])} mm"
    approach = summary.get("closest_approach")
    if approach:
        text += f" at t = {approach['t_s']:.2f} s ({approach['link']!r}, {approach['obstacle']!r})"
    return text


def _status(summary: dict) -> str:
    reasons = summary.get("verdict") or []
    return summary["status"] + (f" ({len(reasons)} reason(s) on stderr)" if reasons else "")


def _mm(metres: float) -> str:
    return _figure(metres * 1e3)


def _figure(value: float) -> str:
    """Three significant digits, trailing zeros kept (4.80, as the docs print it), no bare point."""
    return f"{value:#.3g}".rstrip(".") if math.isfinite(value) else str(value)


def criterion_name(description: dict) -> str:
    """A criterion's name as a person reads it, from its logged description: a sum as
    ``a + 2·b``, the limit guard named after what it guards."""
    kind = description.get("kind") or description.get("name") or "criterion"
    if kind == "limit_guard" and isinstance(description.get("base"), dict):
        return f"{criterion_name(description['base'])}, guarded near the joint limits"
    if kind == "weighted_sum" and isinstance(description.get("terms"), list):
        weights = description.get("weights") or [1.0] * len(description["terms"])
        return " + ".join(
            (f"{weight:g}·" if weight != 1 else "") + criterion_name(term)
            for term, weight in zip(description["terms"], weights)
        )
    return str(kind)


def _omega(log: SimulationLog, summary: dict) -> str:
    """The criterion's name, mean and course; strategy 1's Ω is evaluated along the run for
    comparison, which its controller does not act on."""
    name = criterion_name(log.criterion_description or {})
    mean = summary.get("omega_mean", float(np.mean(log.omega)))
    final = summary.get("omega_final", float(log.omega[-1]))
    controlled = log.metadata.get("task", {}).get("criterion") is not None  # strategy 2's own
    return f"{name}, Ω mean {mean:.4g}, from {float(log.omega[0]):.4g} to {final:.4g}" + (
        "" if controlled else " (evaluated: strategy 1 does not act on it)"
    )


__all__ = ["criterion_name", "json_document", "printed_summary", "summary_table"]
