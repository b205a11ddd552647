"""The paper's controller: stable neural-network adaptive control in Cartesian space (section 4)."""

from __future__ import annotations

import numpy as np

from nnac import networks
from nnac.controllers.base import Controller, TaskSignals
from nnac.controllers.gains import NetworkShape, NeuralGains
from nnac.exceptions import ConfigurationError

BACKENDS = ("compiled", "numpy")


class NeuralAdaptiveController(Controller):
    """u = M̂*ẍ_r + Ĉ*ẋ_r + Ĥ* − K_v s + w,  w = −K_θ(‖θ̂‖_F + θ_max)s,  τ = Jᵀu  (eqs. 9, 10, 17).

    Three row-stacked one-hidden-layer networks learn M*, C* and H* on line with the Lyapunov-derived
    law of eq. 11 (with e-modification), integrated by an explicit Euler step at the control period.
    Nothing is inverted and no dynamic model is used: the controller sees only q, q̇, x, J and the
    desired trajectory.

    Args:
        gains: All gains; the paper's by default.
        shape: Hidden sizes and initialisation; the paper's (5 neurons, seed 0) by default.
        backend: ``"compiled"`` (numba kernel, the default) or ``"numpy"`` (the readable reference in
            :mod:`nnac.networks`). Both compute the same equations; a test holds them to 1e-12.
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
                "backend", f"unknown {backend!r}; valid: {', '.join(BACKENDS)}"
            )
        self.backend = backend
        self.weights: networks.NetworkWeights | None = None

    def reset(self, n, m, period, row_gains=None) -> None:
        """Fresh weights (seeded) and per-row gains for n joints and m task rows."""
        if not (np.isfinite(period) and period > 0):
            raise ConfigurationError("period", f"must be > 0 s, got {period}")
        self.n, self.m, self.period = n, m, float(period)
        self.kv, self.lam = _row_gains(self.gains, m, row_gains)
        self.weights = networks.NetworkWeights.initial(n, m, self.shape)
        sign = 1.0 if self.gains.first_layer_sign == "paper" else -1.0
        g = self.gains
        self._params = np.concatenate(
            [
                self.lam,
                self.kv,
                [g.k_theta, g.theta_max, g.kappa],
                g.gammas(),
                [sign, period],
                g.row_factors(m),
            ]
        )
        self._sizes = (n, m, *self.shape.hidden_sizes())
        self._tau = np.zeros(n)
        self._diag = np.zeros(3 * m + 1)
        if self.backend == "compiled":
            from nnac._kernel import neural_step

            self._kernel = neural_step

    def compute(self, signals: TaskSignals) -> np.ndarray:
        """τ = Jᵀu [N·m], shape (n,); the weights advance by one control period."""
        if self.weights is None:
            raise ConfigurationError("controller", "call reset(n, m, period) before compute")
        if self.backend == "numpy":
            return self._compute_reference(signals)
        self._kernel(
            self.weights.theta, *self._sizes, signals.q, signals.qd, signals.x, signals.jacobian,
            signals.xd, signals.xd_dot, signals.xd_ddot, self._params, self._tau, self._diag,
        )  # fmt: skip
        return self._tau.copy()

    def _compute_reference(self, signals: TaskSignals) -> np.ndarray:
        x_dot = signals.jacobian @ signals.qd
        tracking = networks.tracking_signals(
            signals.x, x_dot, signals.xd, signals.xd_dot, signals.xd_ddot, self.lam
        )
        theta_norm = self.weights.norm()
        outputs = networks.evaluate(self.weights, signals.q, signals.qd)
        u = networks.control_force(outputs, tracking, self.kv, self.gains, theta_norm)
        rates = networks.weight_rates(
            self.weights, signals.q, signals.qd, outputs, tracking, self.gains
        )
        self.weights.theta += self.period * rates.theta
        m = self.m
        self._diag[:m], self._diag[m : 2 * m], self._diag[2 * m : 3 * m] = tracking.e, tracking.s, u
        self._diag[3 * m] = theta_norm
        return signals.jacobian.T @ u

    def state(self) -> np.ndarray:
        """A copy of θ̂, the flat weight vector."""
        return self.weights.theta.copy()

    def feedback_damping(self) -> np.ndarray:
        """K_v + K_θ(‖θ̂‖_F + θ_max) per row with the current weights [N·s/m], (m,): what multiplies s."""
        return self.kv + self.gains.k_theta * (self.weights.norm() + self.gains.theta_max)

    def estimates(self, q: np.ndarray, qd: np.ndarray) -> networks.NetworkOutputs:
        """The networks' current M̂*, Ĉ*, Ĥ* at (q, q̇), for diagnostics."""
        return networks.evaluate(self.weights, q, qd)

    def diagnostic_fields(self) -> dict[str, int | None]:
        """e [m], s [m/s], u [N] (m each) and ‖θ̂‖_F before the step's update (a scalar)."""
        return {"e": self.m, "s": self.m, "u": self.m, "theta_norm": None}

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


def _row_gains(gains: NeuralGains, m: int, row_gains) -> tuple[np.ndarray, np.ndarray]:
    """K_v and Λ on each of the m rows: the task's where it sets them, the gains' on the others.

    A per-row ``kv`` or ``lam`` lists the rows the task leaves to the controller (NaN rows of
    ``row_gains``), in order: the tool rows of an augmented task.
    """
    if row_gains is None:
        return gains.rows(m)
    task_kv, task_lam = (np.asarray(g, dtype=float) for g in row_gains)
    free = np.isnan(task_kv) | np.isnan(task_lam)
    own_kv, own_lam = gains.rows(int(free.sum()))
    kv, lam = task_kv.copy(), task_lam.copy()
    kv[np.isnan(task_kv)] = own_kv[np.isnan(task_kv)[free]]
    lam[np.isnan(task_lam)] = own_lam[np.isnan(task_lam)[free]]
    return kv, lam
