"""``nnac info``: what nnac knows of one arm, or (``--list``) one line per named arm."""

from __future__ import annotations

import argparse

import numpy as np

from nnac.app import arm_list
from nnac.checks import shown
from nnac.exceptions import ConfigurationError
from nnac.setup.overrides import apply_overrides
from nnac.setup.presets import scenario_for
from nnac.setup.row_wording import task_rows


def command_info(args: argparse.Namespace) -> int:
    """``nnac info``: the joints, the start posture and its figures, the default path's margins.

    With ``--list``: one line per named arm instead (:mod:`nnac.app.arm_list`).

    Raises:
        ConfigurationError: ``--list`` with a robot name or a robot option.
    """
    if args.list:
        options = (("--tool", args.tool), ("--axes", args.axes), ("--task", args.task),
                   ("--lock", args.lock))  # fmt: skip
        given = [f"the robot {shown(args.robot)}"] if args.robot else []
        given += [option for option, value in options if value]
        if given:
            raise ConfigurationError(
                "--list",
                f"lists every arm: give it without {' and '.join(given)} "
                "(nnac info NAME describes one arm)",
            )
        print("\n".join(arm_list.arm_lines(arm_list.arm_rows())))
        return 0
    robot_name = args.robot or "planar3r"
    robot_table = {"name": robot_name}
    if args.tool:
        robot_table["tool"] = args.tool
    if args.axes:
        robot_table["axes"] = args.axes
    if args.task:
        robot_table["task"] = args.task
    if args.lock:
        robot_table["lock"] = dict(args.lock)
    scenario = apply_overrides(scenario_for(robot_name), {"robot": robot_table})
    prepared = scenario.prepare()
    robot, start, path = prepared.robot, prepared.start, prepared.path
    print(f"{robot.name}: {robot.urdf_path}")
    rows = task_rows(robot)
    print(f"  tool frame {robot.tool_frame!r}, task rows: {rows} (m = {robot.m}), n = {robot.n}")
    if robot.auto_locked:
        print(f"  locked off the chain: {robot.auto_locked}")
    user_locked = {k: v for k, v in robot.locked_joints.items() if k not in robot.auto_locked}
    if user_locked:
        print(f"  locked: {user_locked}")
    gravity = robot.gravity(prepared.q0)
    print(f"  {'joint':<24}{'lower':>9}{'upper':>9}{'effort':>9}{'damping':>9}{'q0':>9}"
          f"{'gravity':>9}{'share':>7}")  # fmt: skip
    for k, name in enumerate(robot.joint_names):
        print(f"  {name:<24}{robot.lower_limits[k]:9.3f}{robot.upper_limits[k]:9.3f}"
              f"{robot.effort_limits[k]:9.1f}{robot.damping[k]:9.3f}{prepared.q0[k]:9.3f}"
              f"{gravity[k]:9.3f}{100 * start.gravity_share[k]:6.0f}%")  # fmt: skip
    source = (
        "given" if scenario.q0 is not None
        else "catalog" if robot.start_given
        else "chosen for the path" if scenario.path_start(robot) is not None
        else "chosen"
    )  # fmt: skip
    print(f"  start posture ({source}): σ_min(J) = {start.sigma_min:.4g} m/rad (reach "
          f"{start.reach:.3g} m), tool at {np.round(robot.tool_position(prepared.q0), 4).tolist()} m")  # fmt: skip
    print(
        f"  default path: {prepared.trajectory.to_dict()['kind']}, σ_min(J) along it ≥ "
        f"{path.sigma_min:.4g} m/rad, reach margin {path.reach_margin:.3g} m, largest gravity "
        f"load {100 * path.gravity_share:.0f} % (joint {path.gravity_joint!r})"
    )
    print(f"  redundancy n − m = {robot.n - robot.m}")
    return 0
