"""The controller interface: what a real controller sees, and the torque it returns."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np


class TaskSignals(NamedTuple):
    """Everything a controller may use at one control instant: measurements and the desired motion.

    No ground-truth dynamics here: a controller built on these signals could run on a real arm.

    Attributes:
        q: Joint positions [rad], shape (n,).
        qd: Joint velocities [rad/s], shape (n,).
        x: Task coordinates [m], shape (m,).
        jacobian: Task Jacobian J [m/rad], shape (m, n).
        xd: Desired task position x_d [m], shape (m,).
        xd_dot: Desired velocity ẋ_d [m/s], shape (m,).
        xd_ddot: Desired acceleration ẍ_d [m/s²], shape (m,).
    """

    q: np.ndarray
    qd: np.ndarray
    x: np.ndarray
    jacobian: np.ndarray
    xd: np.ndarray
    xd_dot: np.ndarray
    xd_ddot: np.ndarray


class Controller(ABC):
    """A task-space controller: :class:`TaskSignals` in, joint torque τ [N·m] out.

    Subclasses implement :meth:`compute` and :meth:`reset`; they may keep internal state (adaptive
    weights), advanced once per call at the control period given to :meth:`reset`.
    """

    @abstractmethod
    def reset(
        self,
        n: int,
        m: int,
        period: float,
        row_gains: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> None:
        """Prepare for a run with n joints, m task rows and control period ``period`` [s].

        Args:
            row_gains: Per-row (K_v, Λ) that the task imposes, (m,) each; NaN rows keep the
                controller's own gains (the augmented task sets its h rows this way).
        """

    @abstractmethod
    def compute(self, signals: TaskSignals) -> np.ndarray:
        """Joint torque τ [N·m], shape (n,), held over the next control period."""

    def diagnostic_fields(self) -> dict[str, int | None]:
        """Names and sizes of the quantities :attr:`diagnostic_vector` holds, in order.

        A size of None marks a scalar, logged as an (N,) array; an int k, an (N, k) array.
        """
        return {}

    @property
    def diagnostic_vector(self) -> np.ndarray:
        """The last :meth:`compute`'s diagnostics (e, s, …) packed as :meth:`diagnostic_fields` says.

        The simulation copies it into the log once per step, so it must be a flat float array.
        """
        return np.zeros(0)

    def feedback_damping(self) -> np.ndarray | None:
        """The task-space velocity feedback gain per row after :meth:`reset` [N·s/m], (m,), or None.

        The simulation uses it to check, before a run, that the digital loop can hold it.
        """
        return None

    def state(self) -> np.ndarray:
        """A copy of the controller's internal state for diagnostics (weights, estimates), or empty."""
        return np.zeros(0)

    def joint_damping(self, q: np.ndarray, jacobian: np.ndarray) -> np.ndarray | None:
        """The joint-space velocity feedback gain after :meth:`reset`, (n, n) [N·m·s/rad], or None.

        For a controller that damps in joint space; by default None (the check uses
        :meth:`feedback_damping` instead).
        """
        return None

    def to_dict(self) -> dict:
        """A JSON-serialisable description for the run summary."""
        return {"kind": type(self).__name__}
