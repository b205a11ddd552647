"""Arms to try nnac on: the serial arms of example-robot-data with a tool frame each, and random arms.

Nothing here is tuned per arm: an entry says only which file, which frame and which task axes, what
a user would type after ``nnac run --urdf`` (or, by the arm's name, after ``nnac run --robot``).
The tests, ``benchmarks/zero_tuning.py`` and anyone writing a criterion can run the same controller
on all of them.

Random arms (:func:`random_arm_urdf`) are serial chains of revolute joints with links of 0.1–0.5 m
and 0.3–4 kg (rods of radius 4 cm), each joint's axis one of the base axes and each link leaving its
joint at right angles to the axis, with effort limits sized, as an arm's motors are, to a random
1.2–3 times the torque that holds the arm stretched out horizontally (and no weaker than a tenth of
the shoulder's, as wrist motors go).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from nnac.model import catalog

GRAVITY = 9.81
#: The weakest joint of a random arm has at least this share of the shoulder's stretched-out torque
#: (a wrist motor is a fifth to a tenth of a shoulder's on the arms of example-robot-data).
WRIST_SHARE = 0.1


@dataclass(frozen=True)
class ArmEntry:
    """One arm of the collection.

    Attributes:
        name: A short name.
        urdf: The file.
        tool: The tool frame.
        axes: The task axes.
    """

    name: str
    urdf: Path
    tool: str
    axes: str


def example_robot_data_arms() -> list[ArmEntry]:
    """The serial arms of example-robot-data, each with a tool frame and task axes.

    The table is the catalog's (:func:`nnac.model.catalog.example_robot_data_names`): each arm here
    is also ``nnac.Robot.load(name)``. Joints off the base→tool chain (a gripper's, the other
    arm's, a mobile base's) are locked by nnac itself.
    """
    specs = [catalog.resolve(name) for name in catalog.example_robot_data_names()]
    return [ArmEntry(spec.name, spec.urdf, spec.tool_frame, spec.axes) for spec in specs]


def _rod_inertia(mass: float, length: float, along: int, radius: float = 0.04) -> np.ndarray:
    transverse = mass * (3 * radius**2 + length**2) / 12
    diagonal = np.full(3, transverse)
    diagonal[along] = mass * radius**2 / 2
    return diagonal


def random_arm_urdf(seed: int, joints: int | None = None) -> str:
    """The URDF text of a random serial arm (see the module docstring); the tool frame is ``tool``.

    Args:
        seed: Makes the arm (the same seed, the same arm).
        joints: Its number of revolute joints; default random in 3–7.
    """
    rng = np.random.default_rng(seed)
    count = int(rng.integers(3, 8)) if joints is None else int(joints)
    axes = [0] + [int(rng.integers(0, 3)) for _ in range(count - 1)]
    axes[0] = 2  # the first joint turns about the vertical
    lengths = rng.uniform(0.1, 0.5, count)
    masses = rng.uniform(0.3, 4.0, count)
    directions = [int(rng.choice([d for d in range(3) if d != axis])) for axis in axes]
    # the torque that holds the arm stretched horizontally, per joint [N·m]
    reach_of = np.cumsum(lengths[::-1])[::-1]  # from joint j to the tool
    stretched = np.array(
        [
            GRAVITY
            * sum(masses[k] * (reach_of[j] - reach_of[k] + lengths[k] / 2) for k in range(j, count))
            for j in range(count)
        ]
    )
    efforts = np.maximum(stretched * rng.uniform(1.2, 3.0, count), WRIST_SHARE * stretched[0])
    limits = rng.uniform(1.5, 3.0, count)
    unit = np.eye(3)
    links = [
        '<link name="base"><inertial><mass value="5"/>'
        '<inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>'
    ]
    joint_elements = []
    parent, origin = "base", np.array([0.0, 0.0, 0.1])
    for k in range(count):
        offset = lengths[k] * unit[directions[k]]
        inertia = _rod_inertia(masses[k], lengths[k], directions[k])
        links.append(
            f'<link name="l{k + 1}"><inertial><origin xyz="{_xyz(offset / 2)}"/>'
            f'<mass value="{masses[k]:.4f}"/><inertia ixx="{inertia[0]:.6g}" iyy="{inertia[1]:.6g}" '
            f'izz="{inertia[2]:.6g}" ixy="0" ixz="0" iyz="0"/></inertial></link>'
        )
        joint_elements.append(
            f'<joint name="j{k + 1}" type="revolute"><parent link="{parent}"/>'
            f'<child link="l{k + 1}"/><origin xyz="{_xyz(origin)}"/><axis xyz="{_xyz(unit[axes[k]])}"/>'
            f'<limit lower="{-limits[k]:.4f}" upper="{limits[k]:.4f}" effort="{efforts[k]:.2f}" '
            'velocity="3"/></joint>'
        )
        parent, origin = f"l{k + 1}", offset
    links.append('<link name="tool"/>')
    joint_elements.append(
        f'<joint name="tool_joint" type="fixed"><parent link="{parent}"/><child link="tool"/>'
        f'<origin xyz="{_xyz(origin)}"/></joint>'
    )
    body = "\n  ".join(links + joint_elements)
    return f'<?xml version="1.0"?>\n<robot name="random{seed}">\n  {body}\n</robot>\n'


def _xyz(vector) -> str:
    return " ".join(f"{v:.5g}" for v in vector)


def random_arms(folder: str | Path, count: int, first_seed: int = 0) -> list[ArmEntry]:
    """Write ``count`` random arms (seeds ``first_seed``…) into ``folder`` and list them."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    entries = []
    for seed in range(first_seed, first_seed + count):
        path = folder / f"random{seed}.urdf"
        path.write_text(random_arm_urdf(seed))
        entries.append(ArmEntry(f"random{seed}", path, "tool", "xyz"))
    return entries
