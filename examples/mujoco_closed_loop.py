"""Your own MuJoCo simulation, nnac's controller in it: a ClosedLoop driven from a MuJoCo step loop.

    python examples/mujoco_closed_loop.py [--robot panda] [--duration 10] [--armature 0.1] [--no-viewer]

The MuJoCo model here is the arm's URDF compiled the way nnac's MuJoCo plant compiles it
(:func:`nnac.sim.mujoco_model.load_mujoco_arm`: frames, meshes, locked joints as nnac sees them); a
model of your own (``mujoco.MjModel.from_xml_path("arm.xml")``) works the same way provided its
joints carry the URDF's names: the loop below reads and writes MuJoCo's state through a map from
nnac's joint names to MuJoCo's addresses, never by position. ``--armature`` adds reflected rotor
inertia on every joint of the MuJoCo model (the controller is not told). ``--no-viewer`` (and
any machine without a display) skips MuJoCo's passive viewer.
"""

from __future__ import annotations

import argparse
import os
import sys

import mujoco
import numpy as np

try:
    import mujoco.viewer as mujoco_viewer  # GLFW: a desktop's, absent on a headless machine
except ImportError:
    mujoco_viewer = None

from nnac import NnacError
from nnac.setup.presets import scenario_for
from nnac.sim.mujoco_model import load_mujoco_arm


def joint_addresses(model, names) -> tuple[np.ndarray, np.ndarray]:
    """MuJoCo's qpos and dof addresses of the joints ``names``, in that order (a KeyError-free
    lookup: a missing name is reported with the names the model has)."""
    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name) for name in names]
    if min(ids) < 0:
        missing = [name for name, i in zip(names, ids) if i < 0]
        raise SystemExit(f"mujoco_closed_loop: the MuJoCo model has no joint {missing}")
    return model.jnt_qposadr[ids], model.jnt_dofadr[ids]


def run(robot_name: str, duration: float, armature: float, viewer: bool) -> int:
    prepared = scenario_for(robot_name).prepare()  # task, derived gains, start posture
    robot, period = prepared.robot, prepared.scenario.period
    model = load_mujoco_arm(robot, timestep=period, integrator="implicitfast").model
    model.dof_armature[:] += armature
    data = mujoco.MjData(model)
    qpos, dof = joint_addresses(model, robot.joint_names)
    data.qpos[qpos] = prepared.q0
    mujoco.mj_forward(model, data)

    loop = prepared.loop()  # clips τ to the URDF's effort limits
    loop.reset(prepared.q0)
    steps, rows = round(duration / period), prepared.task.tool_dimension
    errors = np.empty(steps)
    window = mujoco_viewer.launch_passive(model, data) if viewer else None
    try:
        for k in range(steps):
            tau = loop.step(data.qpos[qpos].copy(), data.qvel[dof].copy())
            data.qfrc_applied[dof] = tau  # held over the period: one MuJoCo step per period
            mujoco.mj_step(model, data)
            errors[k] = np.linalg.norm(loop.signals.x[:rows] - loop.signals.xd[:rows])
            if window is not None and k % 20 == 0:
                window.sync()
    except NnacError as error:  # the loop refused (a non-finite state): stop sending torques
        print(f"mujoco_closed_loop: stopped at step {k}: {error}", file=sys.stderr)
        return 1
    finally:
        if window is not None:
            window.close()
    last = errors[-min(steps, round(5.0 / period)) :]
    print(
        f"{robot.name} on your MuJoCo model ({model.nv} dofs, armature +{armature:g} kg·m²), "
        f"{duration:g} s at {1 / period:g} Hz: RMS tracking error over the last "
        f"{last.size * period:g} s {np.sqrt(np.mean(last**2)) * 1e3:.2f} mm"
    )
    return 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--robot", default="panda", help="a catalog name or a URDF path")
    parser.add_argument("--duration", type=float, default=10.0, help="simulated seconds")
    parser.add_argument("--armature", type=float, default=0.0, help="added on every joint [kg·m²]")
    parser.add_argument("--no-viewer", action="store_true", help="no MuJoCo window")
    args = parser.parse_args()
    if not args.duration > 0 or args.armature < 0:
        parser.error("--duration must be positive and --armature non-negative")
    viewer = not args.no_viewer and mujoco_viewer is not None and bool(os.environ.get("DISPLAY"))
    try:
        return run(args.robot, args.duration, args.armature, viewer)
    except NnacError as error:
        print(f"mujoco_closed_loop: {error}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
