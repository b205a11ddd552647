"""The library's errors.

Every error nnac raises on purpose derives from :class:`NnacError`, so that a caller can catch the
library's complaints in one ``except`` clause. Each subclass carries the context that a user needs to
fix the input (the file, the frame, the list of valid names) as attributes as well as in the message.

The classes name what went wrong, not where:

- :class:`ConfigurationError`: an input cannot be used as given; change it. Its subclasses say
  which kind of input fails which check, with the figures as attributes:
  :class:`ShapeError` (an array's shape), :class:`JointLimitError` (a joint beyond its URDF position
  limit), :class:`EffortLimitError` (a joint too weak to hold the arm against gravity),
  :class:`SingularConfigurationError` (J singular at a posture), :class:`PathOutOfReachError` (a
  desired path the arm cannot follow; also a :class:`TrajectoryError`),
  :class:`StartCollisionError` (a start posture that touches an obstacle) and
  :class:`WeightsMismatchError` (saved weights that do not fit the controller).
- :class:`NotResetError`: a :class:`~nnac.control.loop.ClosedLoop` or a controller used before its
  ``reset``. A mistake in the order of calls, not in any value, so it is not a
  :class:`ConfigurationError`.
- :class:`SignalError`, :class:`ControlLoopError`, :class:`SimulationDivergedError`: what a running
  loop meets.

The rule for a class split out of :class:`ConfigurationError`: it stays a subclass of it where the
fix is still to change an input (a posture, a path, a file of weights), so that every
``except ConfigurationError`` written before the split still catches it (``nnac run --strategy
both`` names the strategy that cannot run that way); it derives from :class:`NnacError` directly
where no input is wrong (:class:`NotResetError`). Every split-out class keeps the message it had.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import numpy as np

from nnac._messages import shown


def _names(names: Iterable[str]) -> str:
    return ", ".join(shown(name) for name in names)


class NnacError(Exception):
    """Base class of every error raised by nnac."""


class UrdfError(NnacError):
    """A URDF file is missing, malformed or describes something nnac cannot control.

    Attributes:
        path: The URDF file (or ``None`` for a URDF given as a string).
        element: The URDF element at fault (a link, joint or tag name), if one is.
    """

    def __init__(self, message: str, path: str | Path | None = None, element: str | None = None):
        self.path = None if path is None else Path(path)
        self.element = element
        where = f"{shown(self.path)}: " if self.path is not None else ""
        super().__init__(f"{where}{message}")


class FrameNotFoundError(NnacError):
    """The requested frame does not exist in the robot model.

    Attributes:
        frame: The name that was asked for.
        available: The frames that do exist.
    """

    def __init__(self, frame: str, available: Iterable[str], path: str | Path | None = None):
        self.frame = frame
        self.available = list(available)
        self.path = None if path is None else Path(path)
        where = f"{shown(self.path)}: " if self.path is not None else ""
        super().__init__(
            f"{where}no frame named {shown(frame)}; frames that exist: {_names(self.available)}"
        )


class JointNotFoundError(NnacError):
    """A joint named by the user (for example one to lock) does not exist or cannot be used.

    Attributes:
        joint: The name that was asked for.
        available: The joints that could have been meant.
    """

    def __init__(self, joint: str, available: Iterable[str], reason: str = "no joint named"):
        self.joint = joint
        self.available = list(available)
        super().__init__(f"{reason} {shown(joint)}; joints that exist: {_names(self.available)}")


class TaskAxesError(NnacError):
    """The task axes are unknown, repeated, or more than the arm has joints.

    Attributes:
        axes: The axes string that was given.
        valid: The axis letters that are accepted.
    """

    def __init__(self, axes: str, message: str, valid: Iterable[str] = ("x", "y", "z")):
        self.axes = axes
        self.valid = list(valid)
        super().__init__(f"task axes {shown(axes)}: {message} (valid axes: {_names(self.valid)})")


class UnknownRobotError(NnacError):
    """A robot name is neither shipped with nnac nor known from example-robot-data.

    Attributes:
        name: The name that was asked for.
        available: The names that are known, in the order the message lists them.
    """

    def __init__(self, name: str, available: Iterable[str]):
        self.name = name
        self.available = list(available)
        super().__init__(
            f"unknown robot {shown(name)}; known robots: {', '.join(self.available)} "
            "(nnac info --list describes each), or give the path of a URDF file"
        )


class ConfigurationError(NnacError):
    """A parameter (a gain, a shape, a duration, a scenario entry) is invalid.

    Attributes:
        parameter: The name of the offending parameter.
    """

    def __init__(self, parameter: str, message: str):
        self.parameter = parameter
        super().__init__(f"{parameter}: {message}")


class ShapeError(ConfigurationError):
    """An array has the wrong shape.

    Attributes:
        parameter: The name of the array.
        expected: The shape that was expected.
        actual: The shape that was given.
    """

    def __init__(self, parameter: str, expected: tuple[int, ...], actual: tuple[int, ...]):
        self.expected = tuple(expected)
        self.actual = tuple(actual)
        super().__init__(parameter, f"expected shape {self.expected}, got {self.actual}")


class JointLimitError(ConfigurationError):
    """A posture given (a q0, a start posture) puts a joint outside its URDF position limits.

    Attributes:
        parameter: The posture's name (``"q0"``, ``"start_posture"``).
        joint: The first joint outside, by its URDF name.
        value: Its position [rad; m for a prismatic joint].
        limit: The limit it passes, in the same unit.
        side: ``"lower"`` or ``"upper"``: which limit that is.
        lower: Its lower limit.  upper: its upper limit (same unit).
    """

    def __init__(self, parameter: str, joint: str, value: float, lower: float, upper: float):
        self.joint, self.value = joint, float(value)
        self.lower, self.upper = float(lower), float(upper)
        self.side = "lower" if self.value < self.lower else "upper"
        self.limit = self.lower if self.side == "lower" else self.upper
        super().__init__(
            parameter,
            f"joint {shown(joint)} at {value:.4g} is outside its limits [{lower:.4g}, {upper:.4g}]",
        )


class EffortLimitError(ConfigurationError):
    """A joint needs more of its URDF effort limit to hold the arm against gravity than leaves room
    to control it.

    Attributes:
        parameter: ``"effort"``.
        joint: The joint, by its URDF name.
        torque: The gravity torque it needs there [N·m; N for a prismatic joint].
        limit: Its URDF effort limit, in the same unit.
        allowed: The share of the limit that gravity may take [-], in (0, 1].
    """

    def __init__(self, message: str, joint: str, torque: float, limit: float, allowed: float):
        self.joint = joint
        self.torque, self.limit, self.allowed = float(torque), float(limit), float(allowed)
        super().__init__("effort", message)


class SingularConfigurationError(ConfigurationError):
    """The task Jacobian J is singular at a posture: there the tool cannot move along every task
    axis, and the null space that strategy 2 uses is not of dimension n − m. Raised for a start
    posture, and by :meth:`nnac.tasks.augmented.AugmentedTask.measure` at one reached mid-run
    (which :class:`~nnac.control.loop.ClosedLoop` reports as a :class:`ControlLoopError`).

    Attributes:
        parameter: What was being checked (``"q0"``, ``"AugmentedTask"``, ``"gains"``, …).
        q: The posture [rad; m for a prismatic joint], shape (n,); NaN where the caller of
            :class:`~nnac.tasks.augmented.NullSpace` did not give it.
        singular_values: J's singular values at q, descending, shape (m,) [m/rad for position
            rows; 1/1 for orientation rows].
        sigma_min: The smallest of them, in the same unit.
        threshold: The σ_min below which J counts as singular at q (a relative tolerance times
            σ_max), in the same unit; None where the singularity showed as a failed inversion.
    """

    def __init__(
        self,
        parameter: str,
        message: str,
        q: Iterable[float],
        singular_values: Iterable[float],
        threshold: float | None,
    ):
        self.q = np.array(q, dtype=float)
        self.singular_values = np.array(singular_values, dtype=float)
        self.sigma_min = float(self.singular_values[-1])
        self.threshold = None if threshold is None else float(threshold)
        super().__init__(parameter, message)


class StartCollisionError(ConfigurationError):
    """The start posture touches an obstacle or is inside it: no criterion can push the arm out
    of it (a barrier on the distance is undefined where the shapes overlap).

    Attributes:
        parameter: ``"q0"``.
        link: The arm's link that touches (its name in the URDF).
        obstacle: The obstacle's name.
        distance: Their signed distance [m], ≤ 0 (negative: the depth of the overlap).
    """

    def __init__(self, link: str, obstacle: str, distance: float):
        self.link, self.obstacle, self.distance = link, obstacle, float(distance)
        state = "touches" if self.distance == 0 else f"is {-self.distance * 1e3:.3g} mm inside"
        super().__init__(
            "q0",
            f"at the start posture link {shown(link)} {state} {shown(obstacle)} (distance "
            f"{self.distance:.4g} m); move the obstacle or start from another posture (--q0)",
        )


class WeightsMismatchError(ConfigurationError):
    """Saved weights (a state in memory, or a weights file) that do not fit this controller or loop:
    another size, another controller, arm or task, or a non-finite entry.

    Attributes:
        parameter: ``"weights"`` (network weights θ̂) or ``"parameters"`` (an estimate of the
            dynamic parameters).
        what: What differs: ``"size"``, ``"finite"``, or the description key
            (``"controller"``, ``"joint_names"``, ``"task_rows"``).
        expected: What this controller or loop has (a size, a description), or None.
        actual: What the weights give, or None.
        path: The weights file, or None for a state given in memory.
    """

    def __init__(
        self,
        parameter: str,
        message: str,
        what: str,
        expected=None,
        actual=None,
        path: str | Path | None = None,
    ):
        self.what, self.expected, self.actual = what, expected, actual
        self.path = None if path is None else Path(path)
        super().__init__(parameter, message)


class NotResetError(NnacError):
    """A :class:`~nnac.control.loop.ClosedLoop` or a controller was used before its ``reset``.

    Attributes:
        owner: What was used (``"ClosedLoop"``, ``"controller"``).
        called: The method that was called (``"step"``, ``"compute"``, …).
        reset: The call that must come first (``"reset(q0)"``, ``"reset(task, period)"``).
    """

    def __init__(self, owner: str, called: str, reset: str):
        self.owner, self.called, self.reset = owner, called, reset
        super().__init__(f"{owner}: call {reset} before {called}")


class SignalError(NnacError):
    """A signal given to a controller or a loop (q, q̇, x, J, a desired value) is unusable.

    Attributes:
        signal: Its name (``"q"``, ``"jacobian"``, …).
        expected: The shape that was expected, or None where the shape was right.
        actual: The shape that was given (None for something that is not an array).
        reason: What is wrong, in words.
    """

    def __init__(self, signal: str, reason: str, expected=None, actual=None):
        self.signal, self.reason = signal, reason
        self.expected = None if expected is None else tuple(expected)
        self.actual = None if actual is None else tuple(actual)
        super().__init__(f"signal {signal}: {reason}")


class TrajectoryError(NnacError):
    """A desired trajectory cannot be followed (for example its start is out of reach)."""


class PathOutOfReachError(ConfigurationError, TrajectoryError):
    """The scenario's desired path misses the arm's reach: offline inverse kinematics cannot put
    the tool on it. Both a :class:`ConfigurationError` (change the path) and a
    :class:`TrajectoryError` (it cannot be followed).

    Attributes:
        parameter: ``"trajectory"``.
        residual: The largest inverse-kinematics miss along the path [m].
        tolerance: The miss above which the path counts as out of reach [m].
    """

    def __init__(self, message: str, residual: float, tolerance: float):
        self.residual, self.tolerance = float(residual), float(tolerance)
        super().__init__("trajectory", message)


class ControlLoopError(NnacError):
    """The control loop cannot give a safe torque: the task or the controller produced a non-finite
    value, or refused mid-run. On a real arm: stop sending torques.

    Attributes:
        time: Loop time at which it happened [s].
        cause: What happened, and the likely cause.
    """

    def __init__(self, time: float, cause: str):
        self.time = time
        self.cause = cause
        super().__init__(f"control loop failed at t = {time:.4f} s: {cause}")


class SimulationDivergedError(NnacError):
    """The closed loop produced a non-finite or runaway state, torque or weight.

    Attributes:
        time: Simulated time at which the run stopped [s].
        cause: A short description of the likely cause.
        log: The log up to the last finite step (a :class:`nnac.sim.log.SimulationLog`), or None.
    """

    def __init__(self, time: float, cause: str, log: object | None = None):
        self.time = time
        self.cause = cause
        self.log = log
        super().__init__(f"simulation diverged at t = {time:.4f} s: {cause}")


class ViewerStoppedError(NnacError):
    """A run stopped because its observer (a live viewer) failed and was asked to stop the run.

    Attributes:
        log: The run up to the stop (a :class:`nnac.sim.log.SimulationLog`).
        cause: The observer's error.
    """

    def __init__(self, log, cause: Exception):
        self.log, self.cause = log, cause
        super().__init__(
            f"the run stopped at t = {log.t[-1]:.3f} s because the viewer failed: {cause}"
        )


class PlantMismatchError(NnacError):
    """MuJoCo's arm is not nnac's: ``joint``'s row of ``what`` is off by ``error`` (relative) at ``q``."""

    def __init__(self, joint: str, what: str, error: float, tolerance: float, q):
        self.joint, self.what, self.error, self.tolerance, self.q = joint, what, error, tolerance, q
        super().__init__(f"MuJoCo's {what} and Pinocchio's disagree at joint {joint!r}: {error:.2g} of "
                         f"its scale > {tolerance:g} (q = {np.round(q, 3).tolist()})")  # fmt: skip


class NnacWarning(UserWarning):
    """A run that will go ahead, but probably not as the user hopes (gains near the loop's limit).

    Args:
        message: The warning in the library's terms (``strategy "augmented"``).
        command_line: The same in the command line's terms (``--strategy augmented``), where they
            differ; ``nnac`` prints this one.
    """

    def __init__(self, message: str = "", command_line: str | None = None):
        super().__init__(message)
        self.command_line = command_line

    def for_command_line(self) -> str:
        """The warning as the ``nnac`` command prints it."""
        return self.command_line or str(self)


class ViewerError(NnacError):
    """The Meshcat viewer cannot start, or cannot show what it was given."""
