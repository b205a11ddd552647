"""The simulated arm: the ground-truth forward dynamics a controller is run against.

Pinocchio's ABA with the URDF's friction, integrated over one control period with the torque held
(RK4 by default, or semi-implicit Euler, with optional sub-steps). The plant owns the arm's
ground truth (:class:`~nnac.model.ground_truth.GroundTruth`, :attr:`Plant.dynamics`), with Pinocchio
data of its own; the controller's side holds the arm's kinematics only.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from nnac._fast import stop_in_place
from nnac.checks import non_negative, positive, shown
from nnac.exceptions import ConfigurationError
from nnac.model.ground_truth import GroundTruth
from nnac.model.robot import Robot

INTEGRATORS = ("rk4", "euler", "implicit")
#: Largest λ·h each explicit integrator is allowed on the plant's own friction: RK4 is stable to
#: 2.78 on the negative real axis, semi-implicit Euler (q̇ ← (1 − λh) q̇) to 2.
EXPLICIT_LIMITS = {"rk4": 2.5, "euler": 1.8}


def friction_slope(dynamics: GroundTruth | Robot) -> np.ndarray:
    """The URDF friction's largest slope per joint, d + f/ε [N·m·s/rad], (n,)."""
    return dynamics.damping + dynamics.coulomb_friction / dynamics.coulomb_smoothing


class Plant:
    """The simulated arm over one control period at a time.

    Everything it needs is built here, so that :meth:`step` is right from the first call.

    Args:
        robot: The arm's ground truth, or a :class:`~nnac.model.robot.Robot` whose
            :attr:`~nnac.model.robot.Robot.ground_truth` the plant takes (used here and nowhere in
            the controller).
        period: The control period [s]: the torque is held over it.
        integrator: ``"rk4"`` (default), ``"euler"`` (semi-implicit: q̇ first, then q), or
            ``"implicit"``: semi-implicit Euler with the joint friction taken implicitly, for arms
            whose URDF friction is stiff against a light joint (xArm7's last joint: 10⁻⁴ kg·m² against
            2 N·m·s/rad of damping). It solves (M + hD) q̈ = τ − b − F(q̇), D = d + f/ε the friction's
            largest slope, with ABA on a copy of the model whose armature is raised by hD.
        substeps: Integration steps per control period, ≥ 1.
        payload_mass: A point mass [kg] fixed to the tool frame at ``payload_time`` [s]: a
            disturbance of the plant alone (the controller is not told).
        payload_time: When the payload is attached [s].
        joint_stops: Hold each joint inside the URDF's position limits, as an inelastic stop: a
            joint that would pass a limit stays at it and loses its velocity into the limit
            (:attr:`stopped` says when the last step did). False: the limits do not exist for the
            plant.

    Attributes:
        dynamics: The arm's ground truth.
        stopped: Whether the last :meth:`step` held a joint at a limit.

    Raises:
        ConfigurationError: an unknown integrator, a bad period, substep count or payload.
    """

    engine = "pinocchio"

    def __init__(
        self,
        robot: GroundTruth | Robot,
        period: float,
        *,
        integrator: str = "rk4",
        substeps: int = 1,
        payload_mass: float = 0.0,
        payload_time: float = math.inf,
        joint_stops: bool = True,
    ):
        if integrator not in INTEGRATORS:
            mujoco = (
                " (implicitfast is MuJoCo's: --plant mujoco)"
                if integrator == "implicitfast"
                else ""
            )
            raise ConfigurationError(
                "integrator",
                f"unknown {shown(integrator)}; valid: {', '.join(INTEGRATORS)}{mujoco}",
            )
        if not isinstance(substeps, int) or isinstance(substeps, bool) or substeps < 1:
            raise ConfigurationError(
                "substeps", f"must be a whole number >= 1, got {shown(substeps)}"
            )
        self.dynamics = dynamics = robot.ground_truth if isinstance(robot, Robot) else robot
        self.period = positive(period, "period", "s")
        self.integrator = integrator
        self.substeps = substeps
        self.payload_mass = non_negative(payload_mass, "payload_mass", "kg")
        self.payload_time = float(payload_time)
        model = dynamics.model
        if integrator == "implicit":
            model = model.copy()
            model.armature = model.armature + self.period / substeps * friction_slope(dynamics)
        self._model, self._data = model, model.createData()
        self._payload = self._with_payload(model) if self.payload_mass > 0 else None
        self.joint_stops = bool(joint_stops)
        self._lower, self._upper = dynamics.lower_limits, dynamics.upper_limits
        self.stopped = False

    def friction_rate(self, q: np.ndarray) -> float:
        """The fastest decay rate the URDF friction gives the plant at q [1/s]: max eig M⁻¹D."""
        if not self.dynamics.has_friction:
            return 0.0
        mass = self.dynamics.mass_matrix(q)
        rates = np.linalg.eigvals(np.linalg.solve(mass, np.diag(friction_slope(self.dynamics))))
        return float(np.max(rates.real))

    def check_integrator(self, q: np.ndarray) -> None:
        """Refuse an explicit integrator that the URDF friction makes unstable near q [rad].

        Raises:
            ConfigurationError: with the rate, the step and what to change.
        """
        if self.integrator == "implicit":
            return
        h = self.period / self.substeps
        rate = self.friction_rate(q)
        limit = EXPLICIT_LIMITS[self.integrator]
        if rate * h > limit:
            needed = int(np.ceil(rate * self.period / limit))
            raise ConfigurationError(
                "integrator",
                f"the URDF's joint friction makes {self.dynamics.name}'s plant stiff: its fastest rate "
                f"is {rate:.3g} 1/s, so {self.integrator} at h = {h:.3g} s has λ·h = {rate * h:.3g} > "
                f"{limit}; use integrator = 'implicit', or substeps >= {needed}",
            )

    def _with_payload(self, model):
        """A copy of ``model`` with the payload as a point mass at the tool frame."""
        frame = model.frames[self.dynamics.tool_frame_id]
        heavier = model.copy()
        point = pin.Inertia(self.payload_mass, frame.placement.translation, np.zeros((3, 3)))
        heavier.inertias[frame.parentJoint] = heavier.inertias[frame.parentJoint] + point
        return heavier, heavier.createData()

    def step(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray, time: float = 0.0):
        """Advance (q [rad], q̇ [rad/s]) over one period from ``time`` [s] with τ [N·m] held.

        Returns:
            The new (q, q̇), each (n,).
        """
        h = self.period / self.substeps
        model, data = self._model, self._data
        if self._payload is not None and time >= self.payload_time:
            model, data = self._payload

        forward_dynamics = self.dynamics.forward_dynamics

        def accel(q, qd):
            return forward_dynamics(q, qd, tau, data, model)

        for _ in range(self.substeps):
            if self.integrator != "rk4":  # euler, or implicit (friction inside the ABA solve)
                qd = qd + h * accel(q, qd)
                q = q + h * qd
                continue
            a1 = accel(q, qd)
            v2 = qd + 0.5 * h * a1
            a2 = accel(q + 0.5 * h * qd, v2)
            v3 = qd + 0.5 * h * a2
            a3 = accel(q + 0.5 * h * v2, v3)
            v4 = qd + h * a3
            a4 = accel(q + h * v3, v4)
            q = q + (h / 6.0) * (qd + 2.0 * v2 + 2.0 * v3 + v4)
            qd = qd + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        if self.joint_stops:
            return self._stop(q, qd)
        return q, qd

    def _stop(self, q: np.ndarray, qd: np.ndarray):
        """Joints past a limit put back at it, their velocity into it removed (inelastic)."""
        self.stopped = stop_in_place(q, qd, self._lower, self._upper)
        return q, qd
