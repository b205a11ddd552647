"""Picking the task's rows out of a frame's vectors and Jacobians, in the control hot path.

NumPy lets go of the GIL around every fancy index (``a[[0, 2]]``), ``take`` and boolean mask,
however small the array. Once per control step that is harmless alone, but any other Python thread
of the process that then waits for the GIL (a Dask worker's event loop, a thread of the caller's own)
is woken at each release and loses the GIL again at once, thousands of times a second: the step's
own thread pays a futex call and a wait for the mutex each time (``benchmarks/bench_gil.py``
measures it). Basic slices do not release the GIL, so :class:`RowSelection` picks rows with one
wherever the rows allow it.
"""

from __future__ import annotations

from itertools import pairwise

import numpy as np


def _as_slice(rows: tuple[int, ...]) -> slice | None:
    """``rows`` as the slice that picks them in order, if they are evenly spaced, else None."""
    step = rows[1] - rows[0] if len(rows) > 1 else 1
    if step == 0 or any(b - a != step for a, b in pairwise(rows)):
        return None
    stop = rows[-1] + step
    return slice(rows[0], stop if stop >= 0 else None, step)


class RowSelection:
    """Some rows of an array, in a given order, picked without letting go of the GIL.

    Args:
        rows: The row indices, non-negative, in the order wanted, e.g. (0, 2).

    Attributes:
        rows: The row indices, as given.
        indices: The same, as an index array (for compiled code).
    """

    def __init__(self, rows) -> None:
        self.rows = tuple(int(row) for row in rows)
        self.indices = np.array(self.rows, dtype=np.intp)
        self._slice = _as_slice(self.rows)

    def __len__(self) -> int:
        return len(self.rows)

    def take(self, array: np.ndarray, axis: int = 0) -> np.ndarray:
        """``array``'s rows along ``axis``, as a new C-contiguous array (never a view: a
        Pinocchio vector is a view of its data, which the next call overwrites).

        Shape: ``array``'s, with ``len(self)`` along ``axis``.
        """
        if self._slice is not None:
            return array[(slice(None),) * axis + (self._slice,)].copy()
        # rows in no even order (axes "yxz"): one basic index per row, still no release
        return np.stack([array[(slice(None),) * axis + (row,)] for row in self.rows], axis=axis)

    def first(self, count: int) -> RowSelection:
        """The selection of the first ``count`` of these rows."""
        return RowSelection(self.rows[:count])
