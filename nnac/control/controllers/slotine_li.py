"""Baseline (d): Slotine–Li adaptive control with Pinocchio's regressor, from wrong parameters.

The strongest model-structure adaptive peer: it knows the arm's kinematic structure exactly and adapts
the inertial parameters θ (10 per link: m, m·c, I) so that Y(q, q̇, q̇_r, q̈_r) θ̂ = M q̈_r + C q̇_r + g.

Task to joint space (the arm may be redundant): with J⁺ the pseudo-inverse and P = I − J⁺J,

    q̇_r = J⁺ ẋ_r + P ν,   ν = −k_ν (q − q_rest),   ẋ_r = ẋ_d − Λ e   (k_ν: the posture rate),
    q̈_r = d/dt q̇_r (exact: d(J⁺)/dt = −J⁺J̇J⁺ + P J̇ᵀ(JJᵀ)⁻¹ for J of full row rank),
    s = q̇ − q̇_r,   τ = Y θ̂ − K_D s,   dθ̂/dt = −Γ Yᵀ s.

K_D is diagonal, d·diag(M̂(q_0)) with the damping rate d [1/s] with M̂ from the initial estimate: a uniform K_D·I would put the
loop's fastest rate, k_D / eig_min(M), beyond 2/dt on light joints (20 N·m·s/rad on the planar arm
is 2.0·10³ 1/s at 1 ms), and the run would chatter there.

Pinocchio's regressor Y(q, v, a) gives M a + C(q, v) v + g; the law needs C(q, q̇) q̇_r. Pinocchio's
Coriolis matrix is the Christoffel one, symmetric in its two velocities (C(a)b = C(b)a), so
C(q̇) q̇_r = ½[Q(q̇ + q̇_r) − Q(q̇) − Q(q̇_r)] with Q(v) = C(v)v, which the regressor gives exactly.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from nnac.checks import positive
from nnac.control.controllers._common import check_same_arm, dynamics_of, task_errors
from nnac.control.controllers.base import Controller, TaskSignals, checked_signals, signal_shapes
from nnac.exceptions import ConfigurationError, WeightsMismatchError
from nnac.model.ground_truth import GroundTruth
from nnac.model.robot import Robot


def true_parameters(dynamics: GroundTruth | Robot) -> np.ndarray:
    """The arm's inertial parameters from its URDF, (10 n,), Pinocchio's order per link."""
    model = dynamics.model
    return np.concatenate(
        [model.inertias[j].toDynamicParameters() for j in range(1, model.njoints)]
    )


def mixed_regressor(model, data, q, qd, qd_r, qdd_r) -> np.ndarray:
    """Y with Y θ = M(q) q̈_r + C(q, q̇) q̇_r + g(q), shape (n, 10 n)."""
    zero = np.zeros_like(q)
    inertial = pin.computeJointTorqueRegressor(model, data, q, zero, qdd_r).copy()  # M q̈_r + g
    both = pin.computeJointTorqueRegressor(model, data, q, qd + qd_r, zero).copy()  # Q(a+b) + g
    first = pin.computeJointTorqueRegressor(model, data, q, qd, zero).copy()  # Q(a) + g
    second = pin.computeJointTorqueRegressor(model, data, q, qd_r, zero).copy()  # Q(b) + g
    gravity = pin.computeJointTorqueRegressor(model, data, q, zero, zero).copy()  # g
    return inertial + 0.5 * (both - first - second + gravity)


class SlotineLi(Controller):
    """Slotine–Li adaptive control of the task, with a null-space posture reference.

    It is :class:`~nnac.control.controllers.base.Adaptive`: ``adapting = False`` freezes θ̂.

    Args:
        dynamics: The arm's ground truth, handed over explicitly by the code that sets the baseline
            up (of a :class:`~nnac.model.robot.Robot`, its ``ground_truth``): its model gives the
            kinematic structure and the regressor, its true parameters the default estimate.
        initial_parameters: θ̂ at the start, (10 n,). Default: the true ones scaled by
            ``parameter_scale`` (every link 50 % heavier, same centres of mass and radii of gyration).
        parameter_scale: See above. Default 1.5.
        lam: Λ [1/s].  damping_rate: d, the s-feedback rate [1/s]: K_D = d·diag(M̂(q_0)).
        gamma: Γ (one gain for all parameters).
        posture_rate: The null-space posture gain k_ν [1/s].
        rest: q_rest [rad] (default: q at the first step).
    """

    def __init__(self, dynamics: GroundTruth | Robot, initial_parameters: np.ndarray | None = None,
                 parameter_scale: float = 1.5, lam: float = 10.0, damping_rate: float = 20.0,
                 gamma: float = 5.0, posture_rate: float = 1.0,
                 rest: np.ndarray | None = None):  # fmt: skip
        self.dynamics = dynamics = dynamics_of(dynamics)
        truth = true_parameters(dynamics)
        if initial_parameters is None:
            initial_parameters = parameter_scale * truth
        self.initial_parameters = np.asarray(initial_parameters, dtype=float)
        if self.initial_parameters.shape != truth.shape:
            raise ConfigurationError(
                "initial_parameters",
                f"expected shape {truth.shape}, got {self.initial_parameters.shape}",
            )
        self.lam = positive(lam, "lam", "1/s")
        self.damping_rate = positive(damping_rate, "damping_rate", "1/s")
        self.gamma = positive(gamma, "gamma", "")
        self.posture_rate = positive(posture_rate, "posture_rate", "1/s")
        self.rest = None if rest is None else np.asarray(rest, dtype=float)
        self._data = dynamics.model.createData()
        self.adapting = True
        self.parameters = self.initial_parameters.copy()

    def reset(self, task, period: float) -> None:
        """θ̂ back to the initial parameters; q_rest and K_D are taken at the first step."""
        check_same_arm("SlotineLi", self.dynamics, task)
        self.n, self.m = task.robot.n, task.dimension
        self.period = positive(period, "period", "s")
        self.parameters = self.initial_parameters.copy()
        self._rest = self.rest
        self._shapes = signal_shapes(self.n, self.m)
        self._diag = np.zeros(2 * self.m + 1)
        self._kd_joint = None  # set at the first step, from the estimate at q_0

    def _estimated_mass_diagonal(self, q: np.ndarray) -> np.ndarray:
        model, data, zero = self.dynamics.model, self._data, np.zeros_like(q)
        gravity = pin.computeJointTorqueRegressor(model, data, q, zero, zero) @ self.parameters
        diagonal = np.empty(q.size)
        for k in range(q.size):
            unit = np.zeros_like(q)
            unit[k] = 1.0
            column = pin.computeJointTorqueRegressor(model, data, q, zero, unit) @ self.parameters
            diagonal[k] = column[k] - gravity[k]
        return diagonal

    def compute(self, signals: TaskSignals) -> np.ndarray:
        """τ = Y θ̂ − K_D s [N·m], (n,); θ̂ advances by one period unless frozen."""
        signals = checked_signals(signals, self._shapes)
        q, qd, jacobian = signals.q, signals.qd, signals.jacobian
        if self._rest is None:
            self._rest = q.copy()
        if self._kd_joint is None:
            self._kd_joint = self.damping_rate * np.maximum(self._estimated_mass_diagonal(q), 1e-9)
        e, e_dot = task_errors(signals)
        j_dot = self.dynamics.jacobian_time_derivative(q, qd)
        gram = jacobian @ jacobian.T
        pinv = np.linalg.solve(gram, jacobian).T  # J⁺ = Jᵀ(JJᵀ)⁻¹
        projector = np.eye(q.size) - pinv @ jacobian
        xr_dot = signals.xd_dot - self.lam * e
        xr_ddot = signals.xd_ddot - self.lam * e_dot
        nu = -self.posture_rate * (q - self._rest)
        nu_dot = -self.posture_rate * qd
        pinv_dot = -pinv @ j_dot @ pinv + projector @ np.linalg.solve(gram, j_dot).T
        projector_dot = -(pinv_dot @ jacobian + pinv @ j_dot)
        qd_r = pinv @ xr_dot + projector @ nu
        qdd_r = pinv_dot @ xr_dot + pinv @ xr_ddot + projector_dot @ nu + projector @ nu_dot
        s = qd - qd_r
        regressor = mixed_regressor(self.dynamics.model, self._data, q, qd, qd_r, qdd_r)
        tau = regressor @ self.parameters - self._kd_joint * s
        if self.adapting:
            self.parameters = self.parameters - self.period * self.gamma * (regressor.T @ s)
        m = self.m
        self._diag[:m], self._diag[m : 2 * m] = e, e_dot
        self._diag[2 * m] = float(np.linalg.norm(s))
        return tau

    def diagnostic_fields(self) -> dict[str, int | None]:
        return {"e": self.m, "e_dot": self.m, "s_joint_norm": None}

    @property
    def diagnostic_vector(self) -> np.ndarray:
        return self._diag

    def joint_damping(self, q: np.ndarray, jacobian: np.ndarray) -> np.ndarray:
        """K_D = d·diag(M̂(q)) from the current estimate [N·m·s/rad], (n, n)."""
        return np.diag(self.damping_rate * np.maximum(self._estimated_mass_diagonal(q), 1e-9))

    def state(self) -> np.ndarray:
        """θ̂, the current parameter estimate, (10 n,)."""
        return self.parameters.copy()

    def load_state(self, state: np.ndarray) -> None:
        """Continue from the estimate ``state`` (from :meth:`state`), (10 n,).

        Raises:
            WeightsMismatchError: for an estimate of another size or with a non-finite entry.
        """
        state = np.asarray(state, dtype=float)
        if state.shape != self.initial_parameters.shape or not np.all(np.isfinite(state)):
            raise WeightsMismatchError(
                "parameters",
                f"expected {self.initial_parameters.size} finite values, got shape {state.shape}",
                "size" if state.shape != self.initial_parameters.shape else "finite",
                self.initial_parameters.shape,
                state.shape,
            )
        self.parameters = state.copy()

    def to_dict(self) -> dict:
        return {"kind": "slotine_li", "lam": self.lam, "damping_rate": self.damping_rate,
                "gamma": self.gamma, "posture_rate": self.posture_rate}  # fmt: skip
