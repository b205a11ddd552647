"""The load-time cross-check: MuJoCo's arm has the dynamics of nnac's (Pinocchio's) arm.

Loading a URDF into MuJoCo can change it without a word (a fused frame, an inertia MuJoCo would not
take, a joint in another order). Before a run, the joint-space inertia M(q) (``mj_fullM``) and the
bias forces C(q, q̇)q̇ + g(q) (``qfrc_bias``) of the nominal MuJoCo model are compared with
Pinocchio's (CRBA, RNEA with q̈ = 0) at :data:`POSTURES` postures: the arm's neutral posture and
random ones inside the limits (seeded: the check is the same every time), with random q̇ of up to
1 rad/s.

Tolerance: every entry of M within :data:`RELATIVE_TOLERANCE` × max|M|, and every bias force within
:data:`RELATIVE_TOLERANCE` × (max|b| + max|M| · 1 rad/s²). The two libraries agree to 1.2e-11 or better of
that scale on every arm of example-robot-data that MuJoCo loads as given (the massless frames'
floor of :data:`nnac.sim.mujoco_model.MASS_FLOOR` included); the two arms whose moving links'
inertias MuJoCo had to move (:mod:`nnac.sim.mujoco_model`), Romeo's and Allegro's, disagree by 1e-3
or more (TIAGo's base antennas are moved too, but no joint carries them). 1e-8
sits between the two with three orders of margin on one side and five on the other.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin

from nnac.exceptions import PlantMismatchError
from nnac.model.robot import Robot
from nnac.sim.mujoco_model import JointMap

#: How closely MuJoCo's M(q) and bias forces must match Pinocchio's, relative (module docstring).
RELATIVE_TOLERANCE = 1e-8
#: Postures compared: the neutral one and random ones inside the limits.
POSTURES = 4
#: Random postures of a joint without limits are drawn in ±this [rad].
UNBOUNDED_RANGE = np.pi


def postures(robot: Robot, count: int = POSTURES) -> list[tuple[np.ndarray, np.ndarray]]:
    """The (q [rad], q̇ [rad/s]) pairs compared, each (n,): the neutral posture at rest, then
    ``count − 1`` random ones inside the limits (seed 0) with q̇ in ±1 rad/s."""
    lower = np.maximum(robot.lower_limits, -UNBOUNDED_RANGE)
    upper = np.minimum(robot.upper_limits, UNBOUNDED_RANGE)
    rng = np.random.default_rng(0)
    pairs = [(np.clip(np.zeros(robot.n), lower, upper), np.zeros(robot.n))]
    for _ in range(count - 1):
        pairs.append((rng.uniform(lower, upper), rng.uniform(-1.0, 1.0, robot.n)))
    return pairs


def mujoco_dynamics(model, data, joints: JointMap, q: np.ndarray, qd: np.ndarray):
    """MuJoCo's M(q) [kg·m²], (n, n), and bias forces C q̇ + g [N·m], (n,), in nnac's joint order."""
    data.qpos[joints.qpos] = q
    data.qvel[joints.dof] = qd
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    return full[np.ix_(joints.dof, joints.dof)], data.qfrc_bias[joints.dof].copy()


def check_against_pinocchio(robot: Robot, model, joints: JointMap) -> float:
    """Refuse a MuJoCo model whose dynamics are not the robot's (see the module docstring).

    Returns:
        The worst disagreement found, relative to its tolerance's scale.

    Raises:
        PlantMismatchError: naming the deepest joint (in chain order) whose row of M or bias force
            disagrees — a link's inertia enters the rows of the joints that carry it, so the
            deepest row that disagrees is the joint right under the link at fault.
    """
    data = mujoco.MjData(model)
    truth, scratch = robot.ground_truth, robot.model.createData()
    worst = 0.0
    for q, qd in postures(robot):
        mass, bias = mujoco_dynamics(model, data, joints, q, qd)
        expected_mass = truth.mass_matrix(q)
        expected_bias = pin.rnea(robot.model, scratch, q, qd, np.zeros(robot.n))
        scale_m = np.abs(expected_mass).max()
        scale_b = np.abs(expected_bias).max() + scale_m
        rows_m = np.abs(mass - expected_mass).max(axis=1) / scale_m
        rows_b = np.abs(bias - expected_bias) / scale_b
        rows = np.maximum(rows_m, rows_b)
        worst = max(worst, float(rows.max()))
        bad = np.flatnonzero(rows > RELATIVE_TOLERANCE)
        if bad.size:
            joint = int(bad[-1])
            what = "M(q)" if rows_m[joint] >= rows_b[joint] else "the bias forces"
            raise PlantMismatchError(robot.joint_names[joint], what, float(rows[joint]),
                                     RELATIVE_TOLERANCE, q)  # fmt: skip
    return worst
