"""Gains in physical terms, derived per arm from its nominal URDF model at the start posture.

The paper's gains (K_v = 20 N·s/m, Λ = 10 1/s, Γ = 5) are absolute numbers that suit its 1–2 kg
planar arm. :func:`tune` states the same design in terms that carry over to any arm, and turns them
into numbers for this one. All of it is offline, from the nominal model at q₀, as an engineer tunes
from a datasheet: the controller itself never sees M, C or g.

* **Feedback** (DESIGN §7). Near q₀ tool row i of the loop is Λ_x,ii ë + K_v ė + K_v Λ e ≈ 0 with
  Λ_x = (J M⁻¹ Jᵀ)⁻¹ Khatib's task inertia, so a bandwidth ω and damping ratio ζ give
  K_v,i = 2ζω Λ_x,ii and Λ = ω/(2ζ) (a pose task: 1/(J M⁻¹ Jᵀ)_ii in place of Λ_x,ii, see
  :func:`row_inertia`). A row whose URDF Coulomb friction f_x,i (seen through
  J̄ᵀ = Λ_x J M⁻¹) would need more stiffness to hold it within :data:`FRICTION_ERROR` (a pose
  task's orientation rows: :data:`ANGULAR_FRICTION_ERROR`) gets the bandwidth that does,
  ω_i² Λ_x,ii ≥ f_x,i / FRICTION_ERROR, up to what the digital loop holds on one row
  (2ζω_i·dt ≤ :data:`LOOP_MARGIN`/2): the networks' Ĥ* learns the rest of the friction.
* **The h rows** (strategy 2). h = Nᵀ∇Ω has the criterion's units, so the task scales them
  (``h_scale``) until their mean inertia, the diagonal of (J_h M⁻¹ J_hᵀ)⁻¹, is the tool rows'; each
  then gets the same design at a bandwidth :data:`H_BANDWIDTH_SHARE` as high. The default criterion,
  a rest posture, weighs each joint by √(M_jj/max M_kk), so that light wrist joints do not make h
  stiff, and is guarded near the joint limits (:data:`LIMIT_GUARD_SHARE`), so that a light joint,
  which the rest posture holds only weakly, does not drift to its limit while the others hold.
* **Learning** (eq. 11). The output layer of the Ĥ* network integrates s: Ĥ*˙ ≈ Γ s, an integral
  action whose rate against the feedback is Γ/K_v. Each row's output layers get Γ = β K_v,i, so
  every row learns at the rate β (Γ as a diagonal matrix over the rows, ``gamma_rows``: the
  Lyapunov argument holds row by row). The M̂* and Ĉ* outputs multiply ẍ_r = ẍ_d − Λė and
  ẋ_r = ẋ_d − Λe, so their Γ are divided by the squares of the acceleration and speed those reach
  for an error of :data:`ERROR_SHARE` of the path's extent. The hidden layers' law carries the
  square of the output weights, forces of the size F of what the networks must learn, so their
  (common) Γ is divided by F² and by the size of the input, ‖q₀‖².
* **Robust term and leakage** (eq. 17, e-modification). K_θ is set so that the robust term adds a
  share ρ of the smallest K_v at the start, and κ per row so that every row's Ĥ* output layer
  leaks at the paper's rate per unit ‖s‖ (κᵢΓ_H,i = :data:`LEAK`, whatever the row's Γ: a pose
  task's orientation rows have K_v hundreds of times below its position rows').
* **The digital loop.** The fastest damping rate λ of the whole loop (:mod:`nnac.control.stability`) is then
  computed; above λ·dt = :data:`LOOP_MARGIN` the bandwidth of the stiffest rows (the h rows, or the
  tool rows) is lowered in proportion, until it is under the margin. Along the run J_h changes
  (a distance barrier's curvature near an obstacle), so the h rows' K_v is scheduled: the gains
  carry M(q₀)⁻¹ and the limit λ·dt = 1 (:data:`nnac.control.stability.MARGINAL`, where the loop
  is warned about), and each step an h row whose own damping rate (K_v and the robust term)
  would pass it takes the K_v that keeps it there, and the h rows' K_v is cut by one factor where
  they pass it together (:mod:`nnac.control.gain_schedule`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from nnac._stages import staged
from nnac.control.controllers.gains import NetworkShape, NeuralGains
from nnac.control.networks import NetworkWeights
from nnac.control.stability import MARGINAL, loop_stiffness
from nnac.exceptions import SingularConfigurationError
from nnac.model.task_models import task_space_inertia

#: Task bandwidth ω [rad/s] and damping ratio ζ of the tool rows.
BANDWIDTH = 28.0
DAMPING_RATIO = 0.7
#: Bandwidth of the h rows as a share of the tool rows' (the paper: h rows at about half).
H_BANDWIDTH_SHARE = 0.5
#: The criterion's guard near the joint limits (:class:`nnac.tasks.criteria.LimitGuard`): its zone, as a
#: share of each joint's range. A rest posture alone let lightly weighted joints drift to a limit.
LIMIT_GUARD_SHARE = 0.1
#: The tracking error [m] within which the tool rows' stiffness holds the URDF's Coulomb friction,
#: and the orientation error [rad] for a pose task's orientation rows (about 0.2°).
FRICTION_ERROR = 1e-3
ANGULAR_FRICTION_ERROR = 3.5e-3
#: Learning rate β of the output layers against the feedback [1/s], and of the hidden layers.
LEARNING_RATE = 3.0
HIDDEN_LEARNING_RATE = 1.0
#: The M̂* and Ĉ* learning gains are sized for a tracking error of this share of the path's extent.
ERROR_SHARE = 0.2
#: Share of the smallest K_v that the robust term adds at the start.
ROBUST_SHARE = 0.1
#: Leak rate of the Ĥ* output layer per unit ‖s‖ (κΓ_H) [s/m · 1/s], the paper's 0.01 × 5.
LEAK = 0.05
#: The paper's θ_max (the assumed bound on the ideal weights), kept.
THETA_MAX = 10.0
#: Largest λ·dt the tuned loop may have at the start (the digital limit is 2), and how many times
#: the bandwidths are lowered toward it at most.
LOOP_MARGIN = 0.5
CUTS = 8


@dataclass(frozen=True)
class Tuning:
    """Gains derived for one arm, task and period, and the figures they came from.

    Attributes:
        gains: The controller's gains: ``kv`` (and, with friction, ``lam``) per tool row,
            ``gamma_rows`` per task row (tool rows, then h rows), and for strategy 2 ``h_kv`` per
            h row and ``h_lam``.
        h_scale: The factor on h = Nᵀ∇Ω that gives its rows the tool rows' mean inertia, or None.
        report: The figures, JSON-serialisable: ω, ζ, the tool rows' inertia Λ_x,ii [kg] and
            Coulomb friction [N], the gravity force |p| [N], the sag acceleration |Λ_x⁻¹p| [m/s²],
            the reference speed and acceleration [m/s, m/s²], F [N], λ·dt of the loop at the start,
            and the bandwidth asked for where the loop made it lower.
    """

    gains: NeuralGains
    h_scale: float | None = None
    report: dict = field(default_factory=dict)


def inertia_weights(robot, q0: np.ndarray) -> np.ndarray:
    """The rest-posture weights √(M_jj(q₀) / max_k M_kk(q₀)), (n,): light joints weigh less."""
    diagonal = np.diag(robot.mass_matrix(q0))
    return np.sqrt(diagonal / diagonal.max())


def task_inertia(robot, jacobian: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Khatib's task inertia (J M⁻¹ Jᵀ)⁻¹ [kg] for the rows of ``jacobian``, (k, k)
    (:func:`nnac.model.task_models.task_space_inertia`)."""
    return task_space_inertia(robot.mass_matrix(q), jacobian)[0]


def row_inertia(robot, inertia: np.ndarray) -> np.ndarray:
    """The inertia each tool row's feedback is designed for, (m,) [kg, or kg·m² on orientation rows].

    Λ_x,ii for a position task. A pose task couples its position and orientation rows through the
    tool's offset from the wrist, and there Λ_x,ii (the row's inertia with every other row held)
    is many times 1/(J M⁻¹ Jᵀ)_ii (with the other rows free): gains on Λ_x,ii make the whole loop
    several times stiffer than each row's design. A pose task takes 1/(J M⁻¹ Jᵀ)_ii.
    """
    if robot.m == robot.position_rows:
        return np.diag(inertia).copy()
    return 1.0 / np.diag(np.linalg.inv(inertia))


def path_scales(desired) -> tuple[float, float, float]:
    """The extent [m] (farthest point from the start), largest speed [m/s] and acceleration [m/s²]
    of a sampled desired path (:class:`nnac.trajectories.DesiredSamples`)."""
    extent = float(np.max(np.linalg.norm(desired.position - desired.position[0], axis=1)))
    speed = float(np.max(np.linalg.norm(desired.velocity, axis=1)))
    acceleration = float(np.max(np.linalg.norm(desired.acceleration, axis=1)))
    return extent, speed, acceleration


def task_friction(robot, jacobian: np.ndarray, q: np.ndarray) -> np.ndarray:
    """The URDF's Coulomb friction seen at each tool row, Σ_j |J̄ᵀ_ij| f_j [N], (m,)."""
    if not np.any(robot.coulomb_friction):
        return np.zeros(jacobian.shape[0])
    _, j_bar_t = task_space_inertia(robot.mass_matrix(q), jacobian)  # J̄ᵀ = Λ_x J M⁻¹
    return np.abs(j_bar_t) @ robot.coulomb_friction


@dataclass(frozen=True)
class _Arm:
    """What the design reads of the arm at q₀ (all offline, from the nominal model)."""

    rows: np.ndarray  # tool rows' inertia Λ_x,ii [kg]
    inertia: np.ndarray  # Λ_x [kg]
    friction: np.ndarray  # tool rows' Coulomb friction [N]
    gravity: float  # |p| [N]
    sag: float  # |Λ_x⁻¹ p| [m/s²]
    extent: float  # [m]
    speed: float  # [m/s]
    acceleration: float  # [m/s²]
    input_size: float  # max(‖q₀‖², 1) [rad²]
    theta0: float  # ‖θ̂‖ of the initial weights
    h_rows: np.ndarray | None  # the scaled h rows' inertia [kg]
    tolerance: np.ndarray  # per tool row, the friction error allowed [m or rad]
    period: float  # the control period dt [s]


def _design(arm: _Arm, cut: float, h_cut: float, shape: NetworkShape, h_scale) -> Tuning:
    """Every gain for the bandwidths :data:`BANDWIDTH` (friction-raised per row) times ``cut``,
    the h rows' further times ``h_cut``."""
    friction = np.sqrt(arm.friction / (arm.rows * arm.tolerance))  # [rad/s]
    one_row = LOOP_MARGIN / (4 * DAMPING_RATIO * arm.period)  # 2ζω·dt = LOOP_MARGIN / 2
    omega_rows = cut * np.maximum(BANDWIDTH, np.minimum(friction, one_row))
    omega_h = h_cut * H_BANDWIDTH_SHARE * cut * BANDWIDTH
    return _gains(arm, cut * BANDWIDTH, omega_rows, omega_h, DAMPING_RATIO, shape, h_scale)


def _gains(arm: _Arm, omega, omega_rows, omega_h, zeta, shape, h_scale) -> Tuning:
    lam = omega / (2 * zeta)
    lam_rows = omega_rows / (2 * zeta)
    kv = 2 * zeta * omega_rows * arm.rows
    h_gains = {}
    all_kv = kv
    if arm.h_rows is not None:
        h_kv = tuple(float(k) for k in 2 * zeta * omega_h * arm.h_rows)
        h_gains = {"h_kv": h_kv, "h_lam": omega_h / (2 * zeta)}
        all_kv = np.concatenate([kv, h_kv])
    k_min = float(all_kv.min())
    # ẋ_r = ẋ_d − Λe and ẍ_r = ẍ_d − Λė for an error of ERROR_SHARE of the path (or the sag)
    speed = max(arm.speed, lam * ERROR_SHARE * max(arm.extent, arm.sag / omega**2))
    acceleration = max(arm.acceleration, lam * speed)
    # F: the gravity, or the force that accelerates the task inertia as the path and the sag do,
    # or the feedback force at the reference speed, whichever is largest
    push = max(arm.acceleration, lam * arm.speed, lam * arm.sag / omega) / math.sqrt(arm.rows.size)
    inertial = float(np.linalg.norm(arm.inertia @ np.full(arm.rows.size, push)))
    force = max(arm.gravity, inertial, k_min * speed)  # at least the feedback at that speed
    gamma_hidden = HIDDEN_LEARNING_RATE * k_min * shape.hidden_h / (arm.input_size * force**2)
    gains = NeuralGains(
        kv=tuple(float(k) for k in kv),
        lam=lam if np.all(lam_rows == lam) else tuple(float(v) for v in lam_rows),
        kappa=tuple(float(LEAK / (LEARNING_RATE * k)) for k in all_kv),
        k_theta=ROBUST_SHARE * k_min / (arm.theta0 + THETA_MAX),
        theta_max=THETA_MAX,
        gamma_m_hidden=gamma_hidden,
        gamma_m_output=LEARNING_RATE * k_min / acceleration**2,
        gamma_c_hidden=gamma_hidden,
        gamma_c_output=LEARNING_RATE * k_min / speed**2,
        gamma_h_hidden=gamma_hidden,
        gamma_h_output=LEARNING_RATE * k_min,
        gamma_rows=tuple(float(k / k_min) for k in all_kv),
        **h_gains,
    )
    report = {
        "bandwidth_rad_s": omega,
        "damping_ratio": zeta,
        "task_inertia_kg": arm.rows.tolist(),
        "task_friction_N": arm.friction.tolist(),
        "gravity_force_N": arm.gravity,
        "sag_acceleration_m_s2": arm.sag,
        "reference_speed_m_s": speed,
        "reference_acceleration_m_s2": acceleration,
        "force_scale_N": force,
    }
    return Tuning(gains, h_scale, report)


@staged("gain tuning")
def tune(
    robot,
    q0: np.ndarray,
    desired,
    period: float,
    shape: NetworkShape | None = None,
    augmented_task=None,
) -> Tuning:
    """Derive every gain for ``robot`` at q₀ (see the module docstring).

    Args:
        robot: The arm (its nominal model is read here, offline).
        q0: The start posture [rad], (n,).
        desired: The tool rows' desired motion sampled over the run
            (:class:`nnac.trajectories.DesiredSamples`).
        period: The control period [s].
        shape: The networks' sizes and seed (their initial weights set K_θ).
        augmented_task: For strategy 2, the :class:`nnac.tasks.augmented.AugmentedTask` at unit scale
            (its criterion's J_h at q₀ sets the h rows); None for strategy 1.

    Raises:
        SingularConfigurationError: if J is singular at q₀ (no task inertia).
    """
    shape = shape or NetworkShape()
    _, jacobian = robot.kinematics(q0)
    try:
        inertia = task_inertia(robot, jacobian, q0)
    except np.linalg.LinAlgError:
        raise SingularConfigurationError(
            "gains",
            f"J is singular at q0 = {np.round(q0, 4).tolist()}: no task inertia to tune to",
            q0,
            np.linalg.svd(jacobian, compute_uv=False),
            None,  # found by the failed inversion, not by a test of σ_min
        ) from None
    rows = row_inertia(robot, inertia)
    stacked, h_scale, h_rows = jacobian, None, None
    if augmented_task is not None:
        augmented_task.reset(q0)
        _, unit = augmented_task.peek(q0)
        h_inertia = np.diag(task_inertia(robot, unit[robot.m :], q0))  # of h itself, unscaled
        h_scale = math.sqrt(float(h_inertia.mean()) / float(rows.mean()))
        h_rows = h_inertia / h_scale**2
        stacked = np.vstack([jacobian, h_scale * unit[robot.m :]])
    bias = robot.operational_space_model(q0, np.zeros(robot.n)).bias
    extent, speed, acceleration = path_scales(desired)
    arm = _Arm(
        rows=rows,
        inertia=inertia,
        friction=task_friction(robot, jacobian, q0),
        gravity=float(np.linalg.norm(bias)),
        sag=float(np.linalg.norm(np.linalg.solve(inertia, bias))),
        extent=extent,
        speed=speed,
        acceleration=acceleration,
        input_size=max(float(q0 @ q0), 1.0),
        theta0=NetworkWeights.initial(robot.n, stacked.shape[0], shape).norm(),
        h_rows=h_rows,
        tolerance=np.where(
            np.arange(robot.m) < robot.position_rows, FRICTION_ERROR, ANGULAR_FRICTION_ERROR
        ),
        period=period,
    )

    def stiffness(tuning: Tuning):
        gains = tuning.gains
        kv, _ = gains.rows(robot.m, stacked.shape[0] - robot.m)
        damping = kv + gains.k_theta * (arm.theta0 + gains.theta_max)
        return loop_stiffness(robot, stacked, damping, q0, period)

    cut = h_cut = 1.0
    tuning = _design(arm, cut, h_cut, shape, h_scale)
    loop = stiffness(tuning)
    for _ in range(CUTS):  # lower the bandwidth of the stiffest rows, h rows first
        if loop.product <= LOOP_MARGIN:
            break
        if int(np.argmax(loop.row_rates)) >= robot.m:
            h_cut *= LOOP_MARGIN / loop.product
        else:
            cut *= LOOP_MARGIN / loop.product
        tuning = _design(arm, cut, h_cut, shape, h_scale)
        loop = stiffness(tuning)
    if cut < 1.0:
        tuning.report["bandwidth_asked_rad_s"] = BANDWIDTH
    if h_cut < 1.0:
        tuning.report["h_bandwidth_rad_s"] = h_cut * H_BANDWIDTH_SHARE * cut * BANDWIDTH
    tuning.report["loop_rate_dt"] = loop.product
    if augmented_task is None:
        return tuning
    mobility = np.linalg.inv(robot.mass_matrix(q0))
    gains = replace(tuning.gains, h_mobility=0.5 * (mobility + mobility.T), h_rate_limit=MARGINAL,
                    h_torque_share=True)  # fmt: skip
    return Tuning(gains, tuning.h_scale, tuning.report)
