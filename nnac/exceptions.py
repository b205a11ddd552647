"""The library's errors.

Every error nnac raises on purpose derives from :class:`NnacError`, so that a caller can catch the
library's complaints in one ``except`` clause. Each subclass carries the context that a user needs to
fix the input (the file, the frame, the list of valid names) as attributes as well as in the message.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path


def _names(names: Iterable[str]) -> str:
    return ", ".join(repr(name) for name in names)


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
        where = f"{self.path}: " if self.path is not None else ""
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
        where = f"{self.path}: " if self.path is not None else ""
        super().__init__(
            f"{where}no frame named {frame!r}; frames that exist: {_names(self.available)}"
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
        super().__init__(f"{reason} {joint!r}; joints that exist: {_names(self.available)}")


class TaskAxesError(NnacError):
    """The task axes are unknown, repeated, or more than the arm has joints.

    Attributes:
        axes: The axes string that was given.
        valid: The axis letters that are accepted.
    """

    def __init__(self, axes: str, message: str, valid: Iterable[str] = ("x", "y", "z")):
        self.axes = axes
        self.valid = list(valid)
        super().__init__(f"task axes {axes!r}: {message} (valid axes: {_names(self.valid)})")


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
            f"unknown robot {name!r}; known robots: {', '.join(self.available)} "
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
