"""What makes a pair of files not a log that :meth:`nnac.sim.log.SimulationLog.save` wrote: the
checks :meth:`~nnac.sim.log.SimulationLog.load` makes before it builds a log of them."""

from __future__ import annotations

import numpy as np

_REQUIRED = ("t", "q", "qd", "x", "xd", "tau", "saturated")
_STATUSES = ("complete", "degraded", "interrupted", "diverged")


def log_problem(arrays: dict, document) -> str | None:
    """What makes these arrays and this JSON document not a log :meth:`SimulationLog.save` wrote."""
    missing = [k for k in _REQUIRED if k not in arrays]
    if missing:
        return f"no {', '.join(missing)} array"
    if not isinstance(document, dict) or not isinstance(document.get("metadata", {}), dict):
        return "its JSON summary is not a table with a metadata table"
    if document.get("status", "complete") not in _STATUSES:
        return f"unknown status {document.get('status')!r}"
    t = arrays["t"]
    if t.ndim != 1 or t.size == 0:
        return f"t must be a non-empty 1-D array, got shape {t.shape}"
    rows = t.size
    for name, value in arrays.items():
        if value.dtype.kind not in "fiub":
            return f"{name} holds {value.dtype} values, not numbers"
        if value.ndim == 0 or value.shape[0] != rows:
            return f"{name} has shape {value.shape}, not {rows} rows like t"
        if name in ("snap_t", "snap_state"):
            continue
        if not np.all(np.isfinite(value)):
            row = int(np.argwhere(~np.isfinite(value))[0][0])
            return f"{name} has a non-finite value at row {row}"
    if np.any(np.diff(t) <= 0):
        return "t does not increase"
    n, m = arrays["q"].shape[1:] or (0,), arrays["x"].shape[1:] or (0,)
    for name, width in (("q", n), ("qd", n), ("tau", n), ("x", m), ("xd", m)):
        if arrays[name].ndim != 2 or arrays[name].shape[1:] != width or width[0] < 1:
            return f"{name} has shape {arrays[name].shape}, expected ({rows}, {width[0]})"
    return None
