"""The control loop a user drives on a real arm: ``tau = loop.step(q, qd)`` once per period.

:class:`ClosedLoop` is everything between the arm's sensors and its actuators: it measures the task
once, samples the desired motion at the loop's time, builds the :class:`TaskSignals`, calls the
controller, and clips τ to the effort limits. It sees only what a real controller sees: the task's
kinematics, never the arm's dynamics (the loop-stiffness check at a reset is handed them, and does
not keep them). The simulation (:func:`nnac.sim.simulation.simulate`) is this loop with a plant behind
it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from nnac._fast import settle_torque
from nnac.checks import SHOWN_CHARS, boolean, positive, shown
from nnac.control.controllers.base import (
    _FLOAT,
    Adaptive,
    Controller,
    Diagnosed,
    EffortAware,
    TaskSignals,
    checked_state,
)
from nnac.control.stability import LoopStiffness, check_loop
from nnac.control.weights_file import read_weights, weights_description, write_weights
from nnac.exceptions import (
    ConfigurationError,
    ControlLoopError,
    NnacError,
    NotResetError,
    SignalError,
)
from nnac.model.ground_truth import GroundTruth
from nnac.tasks.cartesian import Task
from nnac.trajectories import Trajectory, Transition
from nnac.trajectories.base import as_vector, horizon_steps

#: Steps of desired motion sampled at once beyond a reset's horizon (a trajectory costs nothing
#: per step).
BLOCK = 1000
#: The most memory the desired motion sampled ahead may take by default [bytes]: x_d, ẋ_d, ẍ_d over
#: a reset's, set_trajectory's or move_to's horizon, 3 · 8 bytes per task row per step; a longer one
#: is refused before anything is sampled. :func:`nnac.sim.simulation.simulate` gives the loop its
#: log's budget instead (``--max-log-gb``), which governs there: a log row is larger.
SAMPLE_BUDGET = 2**30


class ClosedLoop:
    """The controller on a task at a fixed control period, driven one step at a time.

    ``reset(q0)`` once, then ``tau = step(q, qd)`` at every period: the loop's time advances by one
    period per step, from 0 at the reset.

    Args:
        task: What is controlled (a :class:`~nnac.tasks.cartesian.CartesianTask`, or strategy 2's
            :class:`~nnac.tasks.augmented.AugmentedTask`) and its desired motion.
        controller: Any :class:`~nnac.control.controllers.Controller`.
        period: The control period dt [s].
        limit_effort: Clip τ to the URDF's effort limits (:attr:`saturated` says when it did),
            and tell an :class:`~nnac.control.controllers.base.EffortAware` controller them at
            each reset (None without the clip).
        sample_budget: The most memory a horizon's desired motion may take [bytes]
            (:data:`SAMPLE_BUDGET`).

    Attributes:
        signals: The last step's :class:`TaskSignals` (what the controller saw).
        saturated: Whether the last step's τ was clipped.
        stiffness: The digital-loop check at the reset (:class:`~nnac.control.stability.LoopStiffness`),
            or None for a controller that does not say its damping.
    """

    def __init__(self, task: Task, controller: Controller, period: float, *, limit_effort=True,
                 sample_budget: float = SAMPLE_BUDGET):  # fmt: skip
        if not isinstance(task, Task):
            raise ConfigurationError("task", f"must be a nnac Task (CartesianTask, AugmentedTask), "
                                             f"got {shown(task)}")  # fmt: skip
        if not all(callable(getattr(controller, name, None)) for name in ("reset", "compute")):
            raise ConfigurationError("controller", f"must be a nnac Controller (reset, compute), "
                                                   f"got {shown(controller)}")  # fmt: skip
        self.task, self.controller = task, controller
        self.robot = task.robot
        self.period = positive(period, "period", "s")
        self.limit_effort = boolean(limit_effort, "limit_effort")
        self.sample_budget = positive(sample_budget, "sample_budget", "bytes")
        self._upper = np.asarray(self.robot.effort_limits, dtype=float)
        self._lower = -self._upper
        self._shape = (self.robot.n,)
        self._k: int | None = None
        self.signals: TaskSignals | None = None
        self.saturated = False
        self.stiffness: LoopStiffness | None = None
        self._relative = bool(task.relative_rows)

    # ------------------------------------------------------------------ running

    def reset(
        self, q0, *, horizon: float | None = None, dynamics: GroundTruth | None = None
    ) -> LoopStiffness | None:
        """Start at q0 [rad], (n,): the task and the controller reset, the loop's time at 0.

        Checks, before any torque is sent, that the digital loop can hold the controller's
        velocity feedback at q0 (refused above λ·dt = 2, a warning above 1). This is the one place
        a run is reset and checked: :func:`nnac.setup.preparation.prepare` and
        :func:`nnac.sim.simulation.simulate` call it.

        Args:
            q0: Real numbers (not text, bools or complex), finite, within the joint limits.
            horizon: Sample (and check) the desired motion over this many seconds now, so that a
                trajectory the arm cannot reach is refused here rather than mid-run; within
                :attr:`sample_budget`.
            dynamics: The arm's ground truth, whose M(q0) the stiffness check needs; used here and
                not kept. Default: rebuilt from the task's URDF (:meth:`GroundTruth.of`).

        Returns:
            The loop-stiffness figures, or None.

        Raises:
            ConfigurationError: bad q0 (ShapeError: of another shape), a horizon that is not a
                number > 0 or whose samples would exceed :attr:`sample_budget` (refused before
                anything is reset or allocated), gains the loop cannot hold, or a controller that
                refuses the task. TrajectoryError: a desired point out of reach or not finite
                within ``horizon``.
        """
        q0 = self.robot.check_configuration(q0, "q0")
        steps = self._horizon_steps(horizon)
        self.task.reset(q0)
        self.controller.reset(self.task, self.period)
        if isinstance(self.controller, EffortAware):
            limits = (self._lower, self._upper) if self.limit_effort else (None, None)
            self.controller.set_effort_limits(*limits)
        # the compiled checks on scratch values: their compiling or loading happens here, not in
        # the first step of a real-time loop
        checked_state(q0.copy(), np.zeros(self.robot.n), self._shape)
        settle_torque(np.zeros(self.robot.n), self._lower, self._upper, self.limit_effort)
        dynamics = GroundTruth.of(self.robot) if dynamics is None else dynamics
        self.stiffness = check_loop(self.task, self.controller, q0, self.period, dynamics)
        self._k, self._origin = 0, 0
        self._sample(0, steps + 1)
        self.signals, self.saturated = None, False
        return self.stiffness

    def step(self, q, qd) -> np.ndarray:
        """One control period: τ [N·m], (n,), to hold until the next step.

        Args:
            q: Measured joint positions [rad], (n,).  qd: measured joint velocities [rad/s], (n,).
                Real numbers: a float64 array is used as it is; anything else is converted only
                from ints and floats (never text, bools, complex numbers or objects).

        Raises:
            NotResetError: before :meth:`reset`.
            SignalError: a q or q̇ of the wrong shape, not real numbers or not finite, naming it
                (nothing is computed).
            ControlLoopError: the task or the controller gave a non-finite value, or refused;
                stop sending torques.
            TrajectoryError: the desired motion went out of reach.
        """
        if self._k is None:
            raise NotResetError("ClosedLoop", "step", "reset(q0)")
        q, qd = checked_state(q, qd, self._shape)
        k = self._k
        row = k - self._first
        if row >= self._xd.shape[0]:
            self._sample(k, BLOCK)
            row = 0
        try:
            x, jacobian = self.task.measure(q)
            xd = self._xd[row]
            if self._relative:  # a pose task: orientation rows as the error against zero
                x, xd = self.task.relative(x, xd)
            signals = TaskSignals(q, qd, x, jacobian, xd, self._xd_dot[row], self._xd_ddot[row])
            self.signals = signals
            tau = self.controller.compute(signals)
        except SignalError as error:
            raise ControlLoopError(k * self.period, self._non_finite_cause(error, q)) from None
        except ControlLoopError:
            raise
        except NnacError as error:  # the task or controller refused mid-run
            raise ControlLoopError(k * self.period, str(error)) from None
        tau = self._torque(tau, k)
        self._k = k + 1
        return tau

    def _torque(self, tau, k: int) -> np.ndarray:
        """The controller's τ as the loop's own float64 copy (clipping must not touch the
        controller's buffer), checked for shape and finiteness, clipped if the loop limits effort
        (:attr:`saturated`)."""
        if type(tau) is np.ndarray and tau.dtype == _FLOAT and tau.shape == self._shape:
            tau = tau.copy()  # C-contiguous, as the compiled check needs
        else:
            try:
                tau = np.array(tau, dtype=np.float64)
            except (TypeError, ValueError):
                tau = None
            if tau is None or tau.shape != self._shape:
                shape = "not numbers" if tau is None else f"shape {tau.shape}"
                raise ControlLoopError(k * self.period, f"the controller returned a torque of "
                                                        f"{shape}, not {self._shape}")  # fmt: skip
        status = settle_torque(tau, self._lower, self._upper, self.limit_effort)
        if status < 0:
            raise ControlLoopError(k * self.period, self.diagnose("the controller returned a "
                                                                 "non-finite torque"))  # fmt: skip
        self.saturated = status == 1
        return tau

    @property
    def time(self) -> float:
        """The loop's time [s]: the time of the next step (0 after a reset)."""
        return 0.0 if self._k is None else self._k * self.period

    @property
    def steps(self) -> int:
        """Steps taken since the reset."""
        return 0 if self._k is None else self._k

    # ------------------------------------------------------------------ desired motion

    def set_trajectory(self, trajectory: Trajectory, *, horizon: float | None = None) -> None:
        """Follow ``trajectory`` from the next step on; its time 0 is the loop's current time.

        The switch is as smooth as the two trajectories make it (use :meth:`move_to` for a
        guaranteed smooth one). The new motion is sampled and checked (real numbers of its
        dimension, finite, within reach) over the horizon before it replaces the old one: a
        refused call changes nothing, and the next steps' desired points are the old path's,
        bit for bit.

        Args:
            trajectory: A :class:`~nnac.trajectories.Trajectory` of the task's dimension.
            horizon: Sample (and check) the new motion over this many seconds now (default
                :data:`BLOCK` steps), within :attr:`sample_budget`.

        Raises:
            NotResetError: before reset.
            ConfigurationError: not a Trajectory, one of another dimension, a horizon that is
                not a number > 0 or over the budget, samples that are not real numbers of the
                right shape, or a trajectory whose ``sample`` raised.
            TrajectoryError: a desired point out of reach or not finite within the horizon.
        """
        if self._k is None:
            raise NotResetError("ClosedLoop", "set_trajectory", "reset(q0)")
        if not isinstance(trajectory, Trajectory):
            raise ConfigurationError(
                "trajectory", f"must be a nnac.trajectories.Trajectory (Circle, MinimumJerkLine, "
                "Lissajous, Transition, PoseTrajectory, or a subclass of your own), got "
                f"{shown(trajectory)}",
            )  # fmt: skip
        self._switch(trajectory, self._horizon_steps(horizon))

    def _switch(self, trajectory: Trajectory, steps: int) -> None:
        """Replace the trajectory and sample it over ``steps`` + 1 steps from now, or, if anything
        fails, leave the old one and its samples exactly as they were."""
        kept = (self.task.trajectory, self._origin, self._first, self._xd, self._xd_dot,
                self._xd_ddot)  # fmt: skip
        try:
            self.task.replace_trajectory(trajectory)
            self._origin = self._k
            self._sample(self._k, steps + 1)
        except BaseException as error:
            if self.task.trajectory is not kept[0]:
                self.task.replace_trajectory(kept[0])  # of the task's dimension: it was taken
            self._origin, self._first, self._xd, self._xd_dot, self._xd_ddot = kept[1:]
            if isinstance(error, Exception) and not isinstance(error, NnacError):
                raise ConfigurationError(
                    "trajectory", f"{type(trajectory).__name__}.sample raised "
                    f"{type(error).__name__}: {str(error)[:SHOWN_CHARS]}",
                ) from error  # fmt: skip
            raise

    def _horizon_steps(self, horizon) -> int:
        """The steps a horizon [s] spans (:data:`BLOCK` for None), within the sample budget."""
        if horizon is None:
            return BLOCK
        return horizon_steps(horizon, self.period, self.task.dimension, self.sample_budget,
                             "ClosedLoop's sample_budget; a simulation's is its log's, "
                             "--max-log-gb")  # fmt: skip

    def move_to(self, goal, duration: float) -> Transition:
        """Move the tool to the setpoint ``goal`` [m], (tool rows,), in ``duration`` [s], smoothly.

        The new desired motion is a :class:`~nnac.trajectories.Transition` from the current desired
        position, velocity and acceleration to ``goal`` at rest, then holds it. Returns it. It is
        checked as :meth:`set_trajectory` checks a trajectory, over ``duration``: a refused call
        keeps the previous motion exactly.

        Args:
            goal: Real numbers (not text, bools or complex), finite, one per tool row.
            duration: A number of seconds > 0, within :attr:`sample_budget`.

        Raises:
            NotResetError: before reset.
            ConfigurationError: a bad goal or duration, or a pose task.
            TrajectoryError: a goal out of reach (the previous motion is kept).
        """
        if self._k is None:
            raise NotResetError("ClosedLoop", "move_to", "reset(q0)")
        if self._relative:  # a Transition's rates are not angular velocities
            raise ConfigurationError(
                "ClosedLoop.move_to",
                "moves a position task's tool; for a pose task give set_trajectory a "
                "PoseTrajectory (a MinimumJerkLine with a MinimumJerkSlerp)",
            )
        tool = self.task.tool_dimension
        goal = as_vector(goal, "goal", tool)
        steps = self._horizon_steps(duration)
        row = self._k - self._first
        if row >= self._xd.shape[0]:
            self._sample(self._k, BLOCK)
            row = 0
        transition = Transition(self._xd[row, :tool], goal, duration,
                                self._xd_dot[row, :tool], self._xd_ddot[row, :tool])  # fmt: skip
        self._switch(transition, steps)
        return transition

    def _sample(self, first: int, count: int) -> None:
        """The desired motion of steps first … first + count − 1 of the current trajectory."""
        times = (np.arange(first, first + count) - self._origin) * self.period
        self._xd, self._xd_dot, self._xd_ddot = self.task.desired(times)
        self._first = first

    # ------------------------------------------------------------------ learning

    @property
    def adapting(self) -> bool:
        """Whether the controller's learnt state advances (False: frozen); False if it does not learn."""
        return isinstance(self.controller, Adaptive) and bool(self.controller.adapting)

    @adapting.setter
    def adapting(self, value: bool) -> None:
        self._adaptive("freeze or resume").adapting = bool(value)

    def save_weights(self, path: str | Path) -> Path:
        """Write the controller's learnt state to ``path`` (.npz), atomically; returns the file.

        Raises:
            ConfigurationError: for a controller that does not learn.
            NotResetError: before reset.
        """
        controller = self._adaptive("save")
        if self._k is None:
            raise NotResetError("ClosedLoop", "save_weights", "reset(q0)")
        return write_weights(
            path, controller.state(), weights_description(self.controller, self.robot, self.task)
        )

    def load_weights(self, path: str | Path) -> None:
        """Continue from a state :meth:`save_weights` wrote, for the same controller on the same arm.

        Call it after :meth:`reset` (a reset starts from fresh weights).

        Raises:
            NnacError: a missing or unreadable file. WeightsMismatchError: weights of another
                controller, arm or task. NotResetError: before reset. ConfigurationError: a
                controller that does not learn.
        """
        controller = self._adaptive("load")
        if self._k is None:
            raise NotResetError("ClosedLoop", "load_weights", "reset(q0)")
        state = read_weights(path, weights_description(self.controller, self.robot, self.task))
        controller.load_state(state)

    def _adaptive(self, what: str):
        if not isinstance(self.controller, Adaptive):
            raise ConfigurationError(
                "ClosedLoop", f"cannot {what} the weights of {type(self.controller).__name__}: "
                "it does not learn",
            )  # fmt: skip
        return self.controller

    # ------------------------------------------------------------------ checks

    def _non_finite_cause(self, error: SignalError, q: np.ndarray) -> str:
        if error.signal in ("x", "jacobian"):
            return (
                f"the task's coordinates or Jacobian became non-finite at q = "
                f"{np.round(q, 4).tolist()} (for strategy 2: is the criterion defined there, e.g. "
                "inside its joint-limit barrier?)"
            )
        return str(error)

    def diagnose(self, what: str) -> str:
        """``what`` went wrong, with the likely cause spelt out (‖θ̂‖, the loop's stiffness)."""
        hints = []
        controller = self.controller
        if isinstance(controller, Diagnosed) and "theta_norm" in controller.diagnostic_fields():
            offset = 0
            for name, size in controller.diagnostic_fields().items():
                if name == "theta_norm":
                    hints.append(f"‖θ̂‖ = {controller.diagnostic_vector[offset]:.3g}")
                offset += 1 if size is None else size
        if self.stiffness is not None:
            hints.append(f"at the start {self.stiffness.describe()}")
        hints.append(
            "likely gains too stiff for the control period (lower K_v, Λ or Γ, or shorten the "
            "period) or a singular configuration"
        )
        return f"{what}; " + "; ".join(hints)
