"""The rows a run's log is recorded into while its loop runs, and the log they become.

:class:`LogRecorder` preallocates every row of a run (one compiled call writes each step) and
turns them into a :class:`~nnac.sim.log.SimulationLog` at the end.
"""

from __future__ import annotations

import numpy as np

from nnac._fast import log_row
from nnac.sim.log import SimulationLog

#: The per-step vector of a task or controller that logs nothing.
NOTHING = np.zeros(0)


class LogRecorder:
    """Preallocated rows for a run of ``steps`` control periods (``steps + 1`` rows).

    Args:
        steps: Control periods in the run.
        n: Joints.  tool: tool rows of the task (the log's x).
        diagnostic_fields, task_fields: What the controller's and the task's per-step vectors hold
            (name → size, None for a scalar).
    """

    def __init__(self, steps: int, n: int, tool: int, diagnostic_fields: dict, task_fields: dict):
        rows = steps + 1
        self.diagnostic_fields, self.task_fields = diagnostic_fields, task_fields
        self.q, self.qd = np.empty((rows, n)), np.empty((rows, n))
        self.x, self.xd = np.empty((rows, tool)), np.empty((rows, tool))
        self.tau = np.empty((rows, n))
        self.diagnostics = np.empty((rows, field_width(diagnostic_fields)))
        self.task = np.empty((rows, field_width(task_fields)))
        self.saturated = np.zeros(rows, dtype=bool)
        self.stopped = np.zeros(rows, dtype=bool)
        self.snapshot_t: list[float] = []
        self.snapshot_state: list[np.ndarray] = []
        self._write_row = log_row()

    def record(self, k: int, q, qd, x, xd, tau, saturated: bool, task=NOTHING, diagnostics=NOTHING):
        """Write row k: the joint state, the task's x and x_d (their tool rows), τ, whether τ was
        clipped, the task's and the controller's per-step vectors (empty when they log none).

        One compiled call when every vector is a contiguous float64 array, numpy otherwise.
        """
        self.saturated[k] = saturated
        try:
            if self._write_row(k, q, qd, x, xd, tau, task, diagnostics, self.q, self.qd, self.x,
                               self.xd, self.tau, self.task, self.diagnostics):  # fmt: skip
                return
        except TypeError:  # a vector of another type or layout: numpy converts it
            pass
        tool = self.x.shape[1]
        self.q[k], self.qd[k], self.tau[k] = q, qd, tau
        self.x[k], self.xd[k] = x[:tool], xd[:tool]
        self.task[k], self.diagnostics[k] = task, diagnostics

    def task_values(self, k: int) -> dict[str, np.ndarray | float]:
        """The task's quantities of row k by name (a scalar for a size-None field)."""
        return {name: v[0] for name, v in unpack(self.task[k : k + 1], self.task_fields).items()}

    def log(self, times: np.ndarray, rows: int, status: str, metadata: dict) -> SimulationLog:
        """The first ``rows`` rows (only complete ones, at least 1) as a :class:`SimulationLog`."""
        rows = max(rows, 1)
        log = SimulationLog(
            t=times[:rows], q=self.q[:rows], qd=self.qd[:rows], x=self.x[:rows], xd=self.xd[:rows],
            tau=self.tau[:rows], saturated=self.saturated[:rows], stopped=self.stopped[:rows],
            diagnostics=unpack(self.diagnostics[:rows], self.diagnostic_fields),
            task_values=unpack(self.task[:rows], self.task_fields), metadata=metadata, status=status,
        )  # fmt: skip
        kept = [i for i, t in enumerate(self.snapshot_t) if t <= log.t[-1] + 1e-12]
        if kept:
            log.snapshots = {
                "t": np.array(self.snapshot_t)[kept],
                "state": np.array(self.snapshot_state)[kept],
            }
        return log


def field_width(fields: dict[str, int | None]) -> int:
    """The length of a flat vector packed as ``fields`` says."""
    return sum(1 if size is None else size for size in fields.values())


def unpack(block: np.ndarray, fields: dict[str, int | None]) -> dict[str, np.ndarray]:
    """Split a (N, width) block into named arrays: (N, size), or (N,) for a scalar (size None)."""
    out, offset = {}, 0
    for name, size in fields.items():
        if size is None:
            out[name] = block[:, offset].copy()
            offset += 1
        else:
            out[name] = block[:, offset : offset + size].copy()
            offset += size
    return out
