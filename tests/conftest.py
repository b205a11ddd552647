"""Shared fixtures: robots are loaded once per test session."""

from __future__ import annotations

import atexit
import functools
import re
import shutil
import tempfile
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest

from nnac import Robot
from nnac.model.catalog import shipped_robots_dir
from nnac.model.collection import random_arm_urdf
from nnac.tasks.criteria import RedundancyCriterion


@functools.cache
def load_robot(name: str) -> Robot:
    """A catalog robot, loaded once and shared (tests must not mutate it)."""
    return Robot.load(name)


def controller_task(n: int, m: int, tool: int) -> SimpleNamespace:
    """What a controller's reset reads of a task: n joints, m rows of which ``tool`` are the tool's."""
    return SimpleNamespace(robot=SimpleNamespace(n=n), dimension=m, tool_dimension=tool)


def joint_origin(robot: Robot, joint: int, q: np.ndarray) -> np.ndarray:
    """The world position [m] of joint ``joint``'s origin at q (the robot's reduced model)."""
    model = robot.task_kinematics.model
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    return data.oMi[joint].translation.copy()


@functools.cache
def random_arm(seed: int, joints: int, orientation: str = "none") -> Robot:
    """Random arm ``seed`` of the collection with ``joints`` joints, task xyz (and ``orientation``),
    loaded once (its URDF written to a folder of its own). Its start posture is given, 0.4 cos(k)
    rad for joint k = 1…n (inside every random arm's limits), not searched for (a minute)."""
    folder = Path(tempfile.mkdtemp(prefix="nnac-random-arm-"))
    atexit.register(shutil.rmtree, folder, ignore_errors=True)  # the suite leaves no folder behind
    urdf = folder / f"random_{seed}_{joints}.urdf"
    urdf.write_text(random_arm_urdf(seed, joints), encoding="utf-8")
    start = 0.4 * np.cos(np.arange(1.0, joints + 1.0))
    return Robot(urdf, tool_frame="tool", axes="xyz", orientation=orientation, start_posture=start)


def weak_random_arm(folder: Path) -> Path:
    """Random arm 3 with 4 joints and every effort limit cut to 2 % (too weak to hold itself in
    most postures), written to ``folder / "weak.urdf"``."""
    text = random_arm_urdf(3, joints=4)
    weak = re.sub(r'effort="([\d.]+)"', lambda m: f'effort="{float(m.group(1)) * 0.02:.4f}"', text)
    path = folder / "weak.urdf"
    path.write_text(weak, encoding="utf-8")
    return path


@pytest.fixture
def planar3r() -> Robot:
    return load_robot("planar3r")


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


@pytest.fixture
def odd_arm(tmp_path) -> str:
    """The path of the planar arm with a first link whose inertia no rigid body has (I1 + I2 <
    I3): a warning as it loads. Its own file, so no earlier load of it is cached."""
    text = (shipped_robots_dir() / "planar3r.urdf").read_text(encoding="utf-8")
    first = 'ixx="0.001" ixy="0" ixz="0" iyy="0.041666666666666664"'
    assert first in text
    urdf = tmp_path / "odd_inertia.urdf"
    urdf.write_text(
        text.replace(first, 'ixx="0.001" ixy="0" ixz="0" iyy="0.001"'), encoding="utf-8"
    )
    return str(urdf)


def random_configuration(robot: Robot, rng: np.random.Generator, spread: float = 1.5) -> np.ndarray:
    """A random configuration inside the joint limits (and within ±spread rad)."""
    low = np.maximum(robot.lower_limits, -spread)
    high = np.minimum(robot.upper_limits, spread)
    return rng.uniform(low, high)


class ElbowAt(RedundancyCriterion):
    """Ω = ½ (q₂ − 1.2)²: a user's own criterion (nnac cannot rebuild it from a log's description)."""

    def value(self, q):
        return 0.5 * (q[1] - 1.2) ** 2

    def gradient(self, q):
        gradient = np.zeros_like(q)
        gradient[1] = q[1] - 1.2
        return gradient
