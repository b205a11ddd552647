"""Something that watches a run as it is simulated (a live viewer): its rate and its error policy."""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable

import numpy as np

from nnac.checks import positive, shown
from nnac.exceptions import ConfigurationError, NnacWarning

ERROR_POLICIES = ("continue", "stop")


class Observer:
    """Calls ``callback(t, q, task_values)`` about ``rate`` times per simulated second.

    The callback only reads (it may sleep, to pace the run to the wall clock). If it raises, the
    run goes on without it (``errors="continue"``: one warning) or stops there, keeping its log
    (``errors="stop"``: :func:`nnac.sim.simulation.simulate` then raises
    :class:`~nnac.exceptions.ViewerStoppedError`).

    Args:
        callback: ``callback(t [s], q [rad] (n,), task_values)``, ``task_values`` the task's logged
            quantities by name (h and the criterion for strategy 2).
        rate: Calls per simulated second [1/s], > 0.
        errors: ``"continue"`` or ``"stop"``.

    Attributes:
        failure: The callback's error that stopped the run, or None.
    """

    def __init__(self, callback: Callable, rate: float = 30.0, errors: str = "continue"):
        if not callable(callback):
            raise ConfigurationError("observer", f"must be callable, got {shown(callback)}")
        if errors not in ERROR_POLICIES:
            raise ConfigurationError("errors", f"must be 'continue' or 'stop', got {shown(errors)}")
        self.callback, self.rate, self.errors = (
            callback,
            positive(rate, "observer rate", "1/s"),
            errors,
        )
        self.failure: Exception | None = None
        self._every = 0

    def start(self, period: float) -> None:
        """Begin a run at control period ``period`` [s]."""
        self._every = max(1, round(1.0 / (self.rate * period))) if math.isfinite(self.rate) else 1
        self.failure = None

    def due(self, k: int) -> bool:
        """Whether step k is one to show."""
        return self._every > 0 and k % self._every == 0

    def notify(self, t: float, q: np.ndarray, task_values: dict) -> bool:
        """Call the callback; False if the run must stop (the error is kept in :attr:`failure`)."""
        try:
            self.callback(t, q, task_values)
        except Exception as error:  # the viewer is optional: never lose the run to it
            if self.errors == "stop":
                self.failure = error
                return False
            warnings.warn(f"the viewer failed and is left out: {error}", NnacWarning, stacklevel=3)
            self._every = 0
        return True
