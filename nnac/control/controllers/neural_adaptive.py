"""The paper's controller: stable neural-network adaptive control in Cartesian space (section 4)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from nnac.checks import positive, real_floats, shown
from nnac.control import networks
from nnac.control.controllers.base import (
    Controller,
    TaskSignals,
    checked_signals,
    signal_shapes,
    writable,
)
from nnac.control.controllers.gains import NetworkShape, NeuralGains
from nnac.control.gain_schedule import scheduled_kv, scheduled_kv_into
from nnac.control.torque_share import RELEASE_RATE, share_h_torque
from nnac.exceptions import (
    ConfigurationError,
    NotResetError,
    SignalError,
    WeightsMismatchError,
)

if TYPE_CHECKING:
    from nnac.tasks.cartesian import Task

BACKENDS = ("compiled", "numpy")


class NeuralAdaptiveController(Controller):
    """u = M̂*ẍ_r + Ĉ*ẋ_r + Ĥ* − K_v s + w,  w = −K_θ(‖θ̂‖_F + θ_max)s,  τ = Jᵀu  (eqs. 9, 10, 17).

    Three row-stacked one-hidden-layer networks learn M*, C* and H* on line with the Lyapunov-derived
    law of eq. 11 (with e-modification), integrated by an explicit Euler step at the control period.
    Nothing is inverted and no dynamic model is used: the controller sees only q, q̇, x, J and the
    desired trajectory (derived gains schedule the h rows' K_v with a constant M(q₀)⁻¹ fixed offline
    with them, :mod:`nnac.control.gain_schedule`). It is :class:`~nnac.control.controllers.base.Diagnosed`,
    :class:`~nnac.control.controllers.base.TaskDamped`,
    :class:`~nnac.control.controllers.base.Adaptive` (``adapting = False`` freezes the weights) and
    :class:`~nnac.control.controllers.base.EffortAware`: with the gains' ``h_torque_share`` the h
    rows' torque yields to the tool's where τ would pass the loop's effort limits
    (:mod:`nnac.control.torque_share`).

    Args:
        gains: All gains; the paper's by default.
        shape: Hidden sizes, initialisation and input bias; the paper's (5 neurons, seed 0, no
            bias) by default.
        backend: ``"compiled"`` (numba kernel, the default) or ``"numpy"`` (the readable reference in
            :mod:`nnac.control.networks`). Both compute the same equations; a test holds them to 1e-12.
    """

    def __init__(
        self,
        gains: NeuralGains | None = None,
        shape: NetworkShape | None = None,
        backend: str = "compiled",
    ):
        self.gains = gains or NeuralGains()
        self.shape = shape or NetworkShape()
        if backend not in BACKENDS:
            raise ConfigurationError(
                "backend", f"unknown {shown(backend)}; valid: {', '.join(BACKENDS)}"
            )
        self.backend = backend
        self.weights: networks.NetworkWeights | None = None
        self._schedule = None
        self._effort: tuple[np.ndarray, np.ndarray] | None = None
        self._share_at: int | None = None  # where α sits in the diagnostics, or None: no share
        self._alpha = 1.0  # the last step's α: the next may rise from it by RELEASE_RATE·dt
        self.adapting = True

    def reset(self, task: Task, period: float) -> None:
        """Fresh weights (seeded) and per-row gains for the task's n joints and m rows.

        Rows after the task's tool rows (strategy 2's h rows) take the gains' ``h_kv`` and ``h_lam``,
        their K_v scheduled along the run where the gains have ``h_mobility``
        (:mod:`nnac.control.gain_schedule`).

        Raises:
            ConfigurationError: a non-positive period, per-row gains of the wrong length, or an
                ``h_mobility`` of another size than the arm's joints.
        """
        period = positive(period, "period", "s")
        n, m = task.robot.n, task.dimension
        kv, lam = self.gains.rows(task.tool_dimension, m - task.tool_dimension)
        schedule = self._h_schedule(kv, task.tool_dimension, n, m, period)  # may refuse: first
        self.n, self.m, self.period = n, m, period
        self.kv, self.lam, self._schedule = kv, lam, schedule
        self._kv_step = kv.copy()  # the schedule's K_v, kept only once the step is taken
        self.weights = networks.NetworkWeights.initial(n, m, self.shape)
        self._hidden = np.array(self.shape.hidden_sizes(), dtype=np.int64)
        self._bias = int(self.shape.input_bias)
        self._gamma_hidden = np.ascontiguousarray(self.gains.hidden_gammas(), dtype=np.float64)
        self._gamma_output = np.ascontiguousarray(self.gains.output_gammas(m))
        self._kappa = self.gains.kappa_rows(m)
        self._sign = self.gains.regressor_sign_value
        self._shapes = signal_shapes(n, m)
        self._tau = np.zeros(n)
        h_rows = m - task.tool_dimension
        scheduled = h_rows if self._schedule else 0
        shared = bool(h_rows and self.gains.h_torque_share)
        self._tool_rows = task.tool_dimension
        self._diag = np.zeros(3 * m + 1 + scheduled + shared)
        self._kernel_diag = self._diag[: 3 * m + 1]  # the kernel's part; the h rows' shares follow
        self._u = self._diag[2 * m : 3 * m]
        self._kv_shares = self._diag[3 * m + 1 : 3 * m + 1 + scheduled]
        self._share_at = 3 * m + 1 + scheduled if shared else None
        if self.backend == "compiled":
            from nnac.control.neural_kernel import neural_step

            self._kernel = neural_step
            self._warm_up()
        self._effort = None  # the loop sets the limits after each reset (EffortAware)
        self._alpha = 1.0
        if self._share_at is not None:  # loaded here, not in a real-time loop's first step
            read_only = np.zeros((m, n))
            read_only.flags.writeable = False  # a converted Jacobian is read-only
            for jacobian in (np.zeros((m, n)), read_only):
                share_h_torque(np.zeros(n), jacobian, np.zeros(m), self._tool_rows, -np.ones(n),
                               np.ones(n), 1.0)  # fmt: skip

    def _h_schedule(self, kv: np.ndarray, tool_rows: int, n: int, m: int, period: float):
        """What :mod:`nnac.control.gain_schedule` needs, or None without ``h_mobility`` or h rows:
        the derived K_v, the tool rows' count, M₀⁻¹, the rate limit [1/s] and the h rows' shares
        (scratch)."""
        mobility = self.gains.h_mobility
        if mobility is None or m == tool_rows:
            return None
        mobility = np.array(mobility, dtype=np.float64)
        if mobility.shape != (n, n):
            raise ConfigurationError(
                "h_mobility",
                f"is {mobility.shape[0]}×{mobility.shape[1]} but the arm has {n} joints",
            )
        shares = np.ones(m - tool_rows)
        return kv.copy(), tool_rows, mobility, self.gains.h_rate_limit / period, shares

    def _warm_up(self) -> None:
        """Call the kernel once on scratch copies, so that loading it (numba's cache, ~0.2 s) happens
        here and not in the first step of a real-time loop."""
        g, n, m = self.gains, self.n, self.m
        zeros_n, zeros_m = np.zeros(n), np.zeros(m)
        self._kernel(
            self.weights.theta.copy(), self.weights.offsets, self._hidden, self._bias, n, m,
            zeros_n, zeros_n,
            zeros_m, np.zeros((m, n)), zeros_m, zeros_m, zeros_m, self.lam, self.kv,
            self._gamma_hidden, self._gamma_output, g.k_theta, g.theta_max, self._kappa, self._sign,
            0.0, np.zeros(n), np.zeros(3 * m + 1),
        )  # fmt: skip
        if self._schedule:
            kv, tool_rows, mobility, limit, _ = self._schedule
            scheduled_kv_into(kv, np.zeros((m, n)), tool_rows, mobility, limit, 0.0, kv.copy(),
                              np.ones(m - tool_rows))  # fmt: skip

    def compute(self, signals: TaskSignals) -> np.ndarray:
        """τ = Jᵀu [N·m], shape (n,); the weights advance by one control period unless frozen.

        Raises:
            NotResetError: before :meth:`reset`.
            SignalError: for a signal of the wrong shape or with a non-finite entry (then the
                weights are left as they were).
        """
        if self.weights is None:
            raise NotResetError("controller", "compute", "reset(task, period)")
        if self.backend == "numpy":
            return self._compute_reference(checked_signals(signals, self._shapes))
        try:  # the kernel's signature takes only C-contiguous float64 signals; it checks the rest
            bad = self._step(signals)
        except TypeError:  # another type, dtype or layout: converted (or refused), then again
            signals = checked_signals(signals, self._shapes, finite=False)
            bad = self._step(writable(signals))
        if bad < 0:  # a shape that n and m do not allow: named by the conversion's checks
            checked_signals(signals, self._shapes, finite=False)
            raise SignalError("signals", f"do not have the shapes {self._shapes}")
        if bad:
            name = TaskSignals._fields[bad - 1]
            raise SignalError(
                name, f"has a non-finite entry: {np.round(signals[bad - 1], 6).tolist()}"
            )
        self._share_torque(signals.jacobian)
        return self._tau.copy()

    def set_effort_limits(self, lower, upper) -> None:
        """The effort limits the loop clips τ to [N·m], (n,) each, or None where it does not clip:
        with the gains' ``h_torque_share`` the h rows' torque is fitted inside them
        (:mod:`nnac.control.torque_share`). The loop calls it after :meth:`reset`, which forgets
        them.

        Raises:
            ConfigurationError: limits that are not two (n,) arrays of numbers (±inf allowed)
                with lower ≤ upper, or only one of them None.
        """
        if lower is None and upper is None:
            self._effort = None
            return
        try:  # the project's real-number vetting: no text, bools or complex
            limits = np.array([real_floats(lower, "lower"), real_floats(upper, "upper")])
        except (ConfigurationError, ValueError):  # ValueError: two lengths
            limits = None
        n = self.n if self.weights is not None else None
        if (limits is None or limits.ndim != 2 or (n is not None and limits.shape[1] != n)
                or np.isnan(limits).any() or not np.all(limits[0] <= limits[1])):  # fmt: skip
            raise ConfigurationError(
                "effort limits", f"must be two arrays of {n or 'n'} numbers with lower ≤ upper "
                                 f"[N·m], got {shown(lower)} and {shown(upper)}",
            )  # fmt: skip
        self._effort = (limits[0].copy(), limits[1].copy())

    def _share_torque(self, jacobian: np.ndarray) -> None:
        """Fit the h rows' torque inside the effort limits given J_a (m, n)
        (:mod:`nnac.control.torque_share`: α at most the last step's plus RELEASE_RATE·dt), α
        into the diagnostics; nothing without the share, the limits or h rows."""
        if self._share_at is None:
            return
        alpha = 1.0
        if self._effort is not None:  # (n,) each: set_effort_limits checks them after reset
            cap = self._alpha + RELEASE_RATE * self.period  # α rises at a bounded rate
            alpha = share_h_torque(self._tau, jacobian, self._u, self._tool_rows, *self._effort,
                                   cap)  # fmt: skip
        self._alpha = alpha
        self._diag[self._share_at] = alpha

    def _step(self, signals: TaskSignals) -> int:
        """The kernel on ``signals``: its return code (0, −1 for a shape, 1 + a non-finite one)."""
        g = self.gains
        kv = self.kv
        if self._schedule:
            kv = self._scheduled_step_kv(signals)
            if kv is None:
                return -1  # a shape the conversion's checks then name
        code = self._kernel(
            self.weights.theta, self.weights.offsets, self._hidden, self._bias, self.n, self.m,
            *signals,
            self.lam, kv, self._gamma_hidden, self._gamma_output, g.k_theta, g.theta_max,
            self._kappa, self._sign, self.period if self.adapting else 0.0, self._tau,
            self._kernel_diag,
        )  # fmt: skip
        if code == 0 and self._schedule:  # a refused step leaves K_v and its shares as they were
            self.kv[:] = kv
            self._kv_shares[:] = self._schedule[4]
        return code

    def _scheduled_step_kv(self, signals) -> np.ndarray | None:
        """This step's K_v from the compiled schedule, into scratch; None for a Jacobian of
        another shape. Raises TypeError for signals the kernel would refuse (then converted)."""
        kv, tool_rows, mobility, limit, shares = self._schedule
        if len(signals) != len(TaskSignals._fields):
            raise TypeError("the signals are converted first")
        jacobian = signals[3]
        if not (isinstance(jacobian, np.ndarray) and jacobian.dtype == np.float64
                and jacobian.flags.c_contiguous):  # fmt: skip
            raise TypeError("the Jacobian is converted first")  # as the kernel would refuse it
        if jacobian.shape != (self.m, self.n):
            return None
        robust = self._robust_damping()
        scheduled_kv_into(kv, jacobian, tool_rows, mobility, limit, robust, self._kv_step, shares)
        return self._kv_step

    def _compute_reference(self, signals: TaskSignals) -> np.ndarray:
        if self._schedule:
            kv, tool_rows, mobility, limit, _ = self._schedule
            robust = self._robust_damping()
            self.kv, shares = scheduled_kv(kv, signals.jacobian, tool_rows, mobility, limit, robust)
            self._kv_shares[:] = shares
        x_dot = signals.jacobian @ signals.qd
        tracking = networks.tracking_signals(
            signals.x, x_dot, signals.xd, signals.xd_dot, signals.xd_ddot, self.lam
        )
        theta_norm = self.weights.norm()
        outputs = networks.evaluate(self.weights, signals.q, signals.qd)
        u = networks.control_force(outputs, tracking, self.kv, self.gains, theta_norm)
        if self.adapting:
            rates = networks.weight_rates(
                self.weights, signals.q, signals.qd, outputs, tracking, self.gains
            )
            self.weights.theta += self.period * rates.theta
        m = self.m
        self._diag[:m], self._diag[m : 2 * m], self._diag[2 * m : 3 * m] = tracking.e, tracking.s, u
        self._diag[3 * m] = theta_norm
        self._tau[:] = signals.jacobian.T @ u
        self._share_torque(np.ascontiguousarray(signals.jacobian, dtype=np.float64))
        return self._tau.copy()

    def state(self) -> np.ndarray:
        """A copy of θ̂, the flat weight vector, shape (N,)."""
        return self.weights.theta.copy()

    def load_state(self, state: np.ndarray) -> None:
        """Continue from the weights θ̂ ``state`` (from :meth:`state`) after :meth:`reset`.

        Raises:
            NotResetError: before reset.
            WeightsMismatchError: for weights of another size or not finite.
        """
        if self.weights is None:
            raise NotResetError("controller", "load_state", "reset(task, period)")
        state = np.asarray(state, dtype=float)
        if state.shape != self.weights.theta.shape:
            raise WeightsMismatchError(
                "weights",
                f"{state.size} weights, but this controller on {self.n} joints and {self.m} task "
                f"rows with hidden sizes {tuple(self.shape.hidden_sizes())}"
                f"{' and an input bias' if self.shape.input_bias else ''} has "
                f"{self.weights.theta.size}",
                "size",
                self.weights.theta.size,
                state.size,
            )
        if not np.all(np.isfinite(state)):
            raise WeightsMismatchError("weights", "have a non-finite entry", "finite")
        self.weights.theta[:] = state

    def feedback_damping(self) -> np.ndarray:
        """K_v + K_θ(‖θ̂‖_F + θ_max) per row with the current weights [N·s/m], (m,): what multiplies s
        (K_v as the last step scheduled it, :mod:`nnac.control.gain_schedule`)."""
        return self.kv + self._robust_damping()

    def _robust_damping(self) -> float:
        """K_θ(‖θ̂‖_F + θ_max) with the current weights [N·s/m]: the robust term's damping on s."""
        return self.gains.k_theta * (self.weights.norm() + self.gains.theta_max)

    def diagnostic_fields(self) -> dict[str, int | None]:
        """e [m], s [m/s], u [N] (m each) and ‖θ̂‖_F before the step's update (a scalar); under the
        h rows' schedule also ``h_kv_share``, each h row's K_v(t)/K_v [-] (m − tool rows); with the
        h rows' torque share ``h_torque_share``, α [-] (a scalar: 1 where the h rows' torque was
        sent whole, below 1 where it yielded to the limits and while it rises back after;
        :mod:`nnac.control.torque_share`)."""
        fields = {"e": self.m, "s": self.m, "u": self.m, "theta_norm": None}
        if self._schedule:
            fields["h_kv_share"] = self.m - self._schedule[1]
        if self._share_at is not None:
            fields["h_torque_share"] = None
        return fields

    @property
    def diagnostic_vector(self) -> np.ndarray:
        return self._diag

    def to_dict(self) -> dict:
        return {
            "kind": "neural_adaptive",
            "gains": self.gains.to_dict(),
            "shape": self.shape.to_dict(),
            "backend": self.backend,
        }
