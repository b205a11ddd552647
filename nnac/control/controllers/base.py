"""The controller interface: what a real controller sees, and the torque it returns.

A controller is :meth:`Controller.reset` (once per run, with the task and the control period) and
:meth:`Controller.compute` (once per period). What else a controller can do is optional and said by
small protocols, each checked with ``isinstance``:

* :class:`Diagnosed`: per-step quantities for the log (e, s, u, …);
* :class:`TaskDamped` / :class:`JointDamped`: the velocity feedback gain, so that the loop can check
  before a run that the digital loop holds it;
* :class:`Adaptive`: an internal state that learns (network weights, a parameter estimate), which can
  be read, restored and frozen.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import TYPE_CHECKING, NamedTuple, Protocol, runtime_checkable

import numpy as np

from nnac._fast import state_health
from nnac.checks import real_floats
from nnac.exceptions import SignalError

if TYPE_CHECKING:
    from nnac.tasks.cartesian import Task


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


def signal_shapes(n: int, m: int) -> tuple[tuple[int, ...], ...]:
    """The shape of each :class:`TaskSignals` field for n joints and m task rows."""
    return ((n,), (n,), (m,), (m, n), (m,), (m,), (m,))


_FLOAT = np.dtype(np.float64)


def checked_signals(
    signals: TaskSignals, shapes: tuple[tuple[int, ...], ...], finite: bool = True
) -> TaskSignals:
    """``signals`` as C-contiguous float64 arrays of the expected shapes, or a :class:`SignalError`.

    Args:
        shapes: From :func:`signal_shapes`.
        finite: Also refuse a NaN or an infinity (a compiled kernel that checks it itself passes
            False).

    Raises:
        SignalError: naming the first signal of the wrong shape, of a non-numeric type, or with a
            non-finite entry.
    """
    if not _ready(signals, shapes):
        signals = TaskSignals(
            *(_converted(n, v, s) for n, v, s in zip(TaskSignals._fields, signals, shapes))
        )
    if finite:
        for name, value in zip(TaskSignals._fields, signals):
            if not np.isfinite(value).all():
                raise SignalError(name, f"has a non-finite entry: {np.round(value, 6).tolist()}")
    return signals


def writable(signals: TaskSignals) -> TaskSignals:
    """``signals`` with each read-only array copied (a driver's buffer, ``np.frombuffer``): the
    compiled kernels' signatures take writable arrays only, though they write none of these."""
    if all(value.flags.writeable for value in signals):
        return signals
    return TaskSignals(*(v if v.flags.writeable else v.copy() for v in signals))


def _ready(signals: TaskSignals, shapes: tuple[tuple[int, ...], ...]) -> bool:
    """Whether every signal is already a C-contiguous float64 array of its shape: written out
    rather than looped, since the loop pays this every step. Dtypes compare equal, not identical:
    arrays from numba's on-disk cache carry their own float64 dtype object."""
    q, qd, x, jacobian, xd, xd_dot, xd_ddot = signals
    return (
        type(q) is type(qd) is type(x) is type(jacobian) is np.ndarray
        and type(xd) is type(xd_dot) is type(xd_ddot) is np.ndarray
        and q.dtype == _FLOAT
        and qd.dtype == _FLOAT
        and x.dtype == _FLOAT
        and jacobian.dtype == _FLOAT
        and xd.dtype == _FLOAT
        and xd_dot.dtype == _FLOAT
        and xd_ddot.dtype == _FLOAT
        and (q.shape, qd.shape, x.shape, jacobian.shape, xd.shape, xd_dot.shape, xd_ddot.shape)
        == shapes
        and q.flags.c_contiguous
        and qd.flags.c_contiguous
        and x.flags.c_contiguous
        and jacobian.flags.c_contiguous
        and xd.flags.c_contiguous
        and xd_dot.flags.c_contiguous
        and xd_ddot.flags.c_contiguous
    )


def checked_state(q, qd, shape: tuple[int]) -> tuple[np.ndarray, np.ndarray]:
    """:func:`checked_array` of q and q̇, with one compiled pass for both in the usual case.

    Raises:
        SignalError: naming ``q`` or ``qd``, as :func:`checked_array`.
    """
    if (
        type(q) is type(qd) is np.ndarray
        and q.dtype == _FLOAT
        and qd.dtype == _FLOAT
        and q.shape == qd.shape == shape
        and q.flags.c_contiguous
        and qd.flags.c_contiguous
        and state_health(q, qd, math.inf) == 0  # 0: finite (no speed is above infinity)
    ):
        return q, qd
    return checked_array("q", q, shape), checked_array("qd", qd, shape)


def checked_array(name: str, value, shape: tuple[int, ...]) -> np.ndarray:
    """One signal ``value`` as a C-contiguous float64 array of ``shape`` with finite entries.

    Raises:
        SignalError: naming ``name``, for the wrong shape, a non-numeric type or a non-finite entry.
    """
    if not (type(value) is np.ndarray and value.dtype == _FLOAT and value.flags.c_contiguous
            and value.shape == shape):  # fmt: skip
        value = _converted(name, value, shape)
    # one reduction in the usual case; an overflowing sum of finite entries is looked at again
    if not math.isfinite(value.sum()) and not np.isfinite(value).all():
        raise SignalError(name, f"has a non-finite entry: {np.round(value, 6).tolist()}")
    return value


def _converted(name: str, value, shape: tuple[int, ...]) -> np.ndarray:
    """What is not already a C-contiguous float64 array of ``shape``: real numbers only (no
    string, bool, complex or object array converted), then the shape checked."""
    array = real_floats(value, name, SignalError)
    if array.shape != shape:
        raise SignalError(
            name, f"expected shape {shape}, got {array.shape}", expected=shape, actual=array.shape
        )
    return array


class Controller(ABC):
    """A task-space controller: :class:`TaskSignals` in, joint torque τ [N·m] out.

    Subclasses implement :meth:`reset` and :meth:`compute`; they may keep internal state (adaptive
    weights), advanced once per call at the control period given to :meth:`reset`.
    """

    @abstractmethod
    def reset(self, task: Task, period: float) -> None:
        """Prepare for a run of ``task`` (n joints, m rows) at the control period ``period`` [s]."""

    @abstractmethod
    def compute(self, signals: TaskSignals) -> np.ndarray:
        """Joint torque τ [N·m], shape (n,), held over the next control period.

        Raises:
            SignalError: for a signal of the wrong shape or a non-finite one.
        """

    def to_dict(self) -> dict:
        """A JSON-serialisable description for the run summary."""
        return {"kind": type(self).__name__}


@runtime_checkable
class Diagnosed(Protocol):
    """A controller whose per-step quantities (e, s, u, …) are logged."""

    def diagnostic_fields(self) -> dict[str, int | None]:
        """Names and sizes of what :attr:`diagnostic_vector` holds, in order.

        A size of None marks a scalar, logged as an (N,) array; an int k, an (N, k) array.
        """

    @property
    def diagnostic_vector(self) -> np.ndarray:
        """The last :meth:`compute`'s diagnostics packed as :meth:`diagnostic_fields` says (flat)."""


@runtime_checkable
class TaskDamped(Protocol):
    """A controller whose velocity feedback acts on the task rows."""

    def feedback_damping(self) -> np.ndarray:
        """The task-space velocity feedback gain per row after reset [N·s/m], (m,)."""


@runtime_checkable
class JointDamped(Protocol):
    """A controller whose velocity feedback acts in joint space."""

    def joint_damping(self, q: np.ndarray, jacobian: np.ndarray) -> np.ndarray:
        """What multiplies q̇ in τ at (q, J) after reset [N·m·s/rad], (n, n)."""


@runtime_checkable
class EffortAware(Protocol):
    """A controller that shapes its torque to the effort limits the loop clips τ to."""

    def set_effort_limits(self, lower: np.ndarray | None, upper: np.ndarray | None) -> None:
        """The limits τ is clipped to [N·m], (n,) each, or None where the loop does not clip.

        The loop calls it after :meth:`Controller.reset`.
        """


@runtime_checkable
class Adaptive(Protocol):
    """A controller that learns: its state can be read, restored, and frozen.

    Attributes:
        adapting: False freezes the state (the controller then acts with what it has learnt).
    """

    adapting: bool

    def state(self) -> np.ndarray:
        """A copy of the learnt state (network weights, a parameter estimate), flat."""

    def load_state(self, state: np.ndarray) -> None:
        """Continue from ``state`` (as :meth:`state` returned it) after reset.

        Raises:
            ConfigurationError: for a state of another size or with a non-finite entry.
        """
