"""The simulated arm on MuJoCo: the same URDF, a second engine, and the mismatch a real arm has.

:class:`MujocoPlant` is a drop-in for :class:`nnac.sim.plant.Plant` (the same :meth:`step`,
``stopped``, ``period``, ``integrator``, ``substeps``, ``check_integrator``): the torque is held over
the control period through ``qfrc_applied`` and MuJoCo steps ``substeps`` times at period/substeps
(``implicitfast`` by default, as mjctrl's operational-space example; ``implicit``, ``euler``,
``rk4`` by option). There are no actuators: clipping τ to the URDF's effort limits stays the loop's
job, as on the Pinocchio plant. Joint limits are MuJoCo's own soft constraints; the URDF's
``<dynamics>`` are MuJoCo's damping and frictionloss (dry friction as a constraint, where the
Pinocchio plant smooths it as f·tanh(q̇/ε)).

At load, the nominal MuJoCo model is checked against Pinocchio's (:mod:`nnac.sim.mujoco_check`);
then the mismatch asked (:class:`~nnac.sim.plant_options.PlantOptions`) is applied to MuJoCo's
model alone. :attr:`dynamics` stays the nominal URDF's: the loop's stiffness check at a reset reads
it, as a controller's designer would.
"""

from __future__ import annotations

import math
import warnings

import mujoco
import numpy as np

from nnac.checks import non_negative, positive, shown
from nnac.exceptions import ConfigurationError, NnacWarning, PlantMismatchError
from nnac.model.robot import Robot
from nnac.sim.mujoco_check import check_against_pinocchio
from nnac.sim.mujoco_model import MUJOCO_INTEGRATORS, load_mujoco_arm
from nnac.sim.plant import EXPLICIT_LIMITS
from nnac.sim.plant_options import PlantOptions


def _warn(text: str) -> None:
    warnings.warn(f"MuJoCo: {text.strip()}", NnacWarning, stacklevel=2)


def route_warnings() -> None:
    """MuJoCo's warnings (an unstable state, a full constraint buffer) as :class:`NnacWarning`,
    unless the program already handles them (``mujoco.set_mju_user_warning``): MuJoCo's own
    handler prints them on stdout, which ``nnac run --json`` keeps for the JSON, and appends them
    to ``MUJOCO_LOG.TXT`` in the working directory."""
    if mujoco.get_mju_user_warning() is None:
        mujoco.set_mju_user_warning(_warn)


class MujocoPlant:
    """The simulated arm over one control period at a time, on MuJoCo.

    Args:
        robot: The arm (its URDF is loaded into MuJoCo; its Pinocchio model is the reference).
        period: The control period [s]: the torque is held over it.
        integrator: One of :data:`nnac.sim.mujoco_model.MUJOCO_INTEGRATORS`.
        substeps: MuJoCo steps per control period, ≥ 1 (timestep = period / substeps).
        payload_mass, payload_time: A point mass [kg] fixed to the tool frame from
            ``payload_time`` [s] on (the controller is not told).
        joint_stops: MuJoCo's joint limits on the URDF's ranges; False: no limits.
        options: The engine's options and the mismatch (:class:`PlantOptions`, engine mujoco).

    Attributes:
        dynamics: The nominal URDF's ground truth (not MuJoCo's model).
        model, data: MuJoCo's model (the mismatch applied) and data.
        stopped: Whether a joint limit acted during the last :meth:`step`.
        agreement: The load-time cross-check's worst disagreement (relative).

    Raises:
        ConfigurationError: an unknown integrator, a bad period, substep count, payload or option.
        PlantMismatchError: MuJoCo's nominal arm is not nnac's and no mismatch was asked.
        UrdfError: MuJoCo cannot load the URDF.
    """

    engine = "mujoco"

    def __init__(self, robot: Robot, period: float, *, integrator: str = "implicitfast",
                 substeps: int = 1, payload_mass: float = 0.0, payload_time: float = math.inf,
                 joint_stops: bool = True, options: PlantOptions | None = None):  # fmt: skip
        if integrator not in MUJOCO_INTEGRATORS:
            raise ConfigurationError("integrator", f"unknown {shown(integrator)} for the MuJoCo "
                                     f"plant; valid: {', '.join(MUJOCO_INTEGRATORS)}")  # fmt: skip
        if not isinstance(substeps, int) or isinstance(substeps, bool) or substeps < 1:
            raise ConfigurationError(
                "substeps", f"must be a whole number >= 1, got {shown(substeps)}"
            )
        self.options = (options or PlantOptions(engine="mujoco")).check()
        if self.options.engine != "mujoco":
            raise ConfigurationError(
                "plant.engine",
                f"a MujocoPlant takes mujoco's options, got {shown(self.options.engine)}",
            )
        route_warnings()
        self.dynamics = robot.ground_truth
        self.period = positive(period, "period", "s")
        self.integrator, self.substeps = integrator, substeps
        self.payload_mass = non_negative(payload_mass, "payload_mass", "kg")
        self.payload_time = float(payload_time)
        self.joint_stops = bool(joint_stops)
        arm = load_mujoco_arm(robot, timestep=self.period / substeps, integrator=integrator,
                              contacts=self.options.contacts, joint_limits=self.joint_stops,
                              payload=self.payload_mass > 0)  # fmt: skip
        self.arm, self.model = arm, arm.model
        if arm.adjusted_links:
            warnings.warn(f"MuJoCo does not take the inertia of link(s) {', '.join(arm.adjusted_links)} "
                          "as the URDF gives it; moved to the nearest it takes", NnacWarning,
                          stacklevel=2)  # fmt: skip
        try:
            self.agreement = check_against_pinocchio(robot, arm.model, arm.joints)
        except PlantMismatchError as error:
            if not self.options.mismatched:
                raise
            warnings.warn(f"{error} (a mismatch was asked: run anyway)", NnacWarning, stacklevel=2)
            self.agreement = error.error
        self._apply_mismatch(robot)
        self.data = mujoco.MjData(self.model)
        self._qpos, self._dof = arm.joints.qpos, arm.joints.dof
        self._payload = (mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, "nnac_payload")
                         if self.payload_mass > 0 else -1)  # fmt: skip
        self.stopped = False

    def _apply_mismatch(self, robot: Robot) -> None:
        """The options' armature, damping, friction and mass scale, on MuJoCo's model only."""
        model, dof, options = self.model, self.arm.joints.dof, self.options
        for name, field in (("armature", "dof_armature"), ("joint_damping", "dof_damping"),
                            ("joint_friction", "dof_frictionloss")):  # fmt: skip
            values = options.per_joint(name, robot.joint_names)
            if values is not None:
                getattr(model, field)[dof] = values
        if options.mass_scale != 1.0:
            model.body_mass[:] *= options.mass_scale
            model.body_inertia[:] *= options.mass_scale
        mujoco.mj_setConst(model, mujoco.MjData(model))  # derived constants of the changed model

    def check_integrator(self, q: np.ndarray) -> None:
        """Refuse ``rk4`` where the joint damping makes the arm stiff for it near q [rad]
        (``implicitfast``, ``implicit`` and MuJoCo's ``euler`` take damping implicitly).

        Raises:
            ConfigurationError: with the rate, the step and what to change.
        """
        if self.integrator != "rk4" or not np.any(self.model.dof_damping):
            return
        data = mujoco.MjData(self.model)
        data.qpos[self._qpos] = q
        mujoco.mj_forward(self.model, data)
        mass = np.zeros((self.model.nv, self.model.nv))
        mujoco.mj_fullM(self.model, data, mass)
        rate = float(
            np.max(np.linalg.eigvals(np.linalg.solve(mass, np.diag(self.model.dof_damping))).real)
        )
        h = self.period / self.substeps
        if rate * h > EXPLICIT_LIMITS["rk4"]:
            raise ConfigurationError(
                "integrator",
                f"the joint damping makes {self.dynamics.name}'s MuJoCo plant stiff: its fastest "
                f"rate is {rate:.3g} 1/s, so rk4 at h = {h:.3g} s has λ·h = {rate * h:.3g} > "
                f"{EXPLICIT_LIMITS['rk4']}; use integrator = 'implicitfast', or substeps >= "
                f"{int(np.ceil(rate * self.period / EXPLICIT_LIMITS['rk4']))}",
            )

    def step(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray, time: float = 0.0):
        """Advance (q [rad], q̇ [rad/s]) over one period from ``time`` [s] with τ [N·m] held.

        Returns:
            The new (q, q̇), each (n,).
        """
        model, data = self.model, self.data
        if self._payload >= 0:
            model.body_mass[self._payload] = self.payload_mass if time >= self.payload_time else 0.0
        data.qpos[self._qpos] = q
        data.qvel[self._dof] = qd
        data.qfrc_applied[self._dof] = tau
        stopped = False
        for _ in range(self.substeps):
            mujoco.mj_step(model, data)
            stopped = stopped or data.nl > 0  # joint-limit rows in this step's constraints
        self.stopped = stopped
        return data.qpos[self._qpos].copy(), data.qvel[self._dof].copy()
