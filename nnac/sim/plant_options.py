"""Which engine simulates the arm, and what the plant has that the nominal URDF has not.

The ``[plant]`` table of a scenario (``nnac run --plant``, ``--armature``, ``--joint-damping``,
``--joint-friction``, ``--mass-scale``, ``--contacts``). The mismatch entries change the simulated
arm only: the controller, its derived gains and the model-based baselines keep the nominal URDF's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nnac.checks import positive, real_vector, shown
from nnac.exceptions import ConfigurationError, ShapeError

#: The engines a plant can run on.
ENGINES = ("pinocchio", "mujoco")
#: The mismatch entries, per joint (one number for all, or one each), and their units.
PER_JOINT = {"armature": "kg·m²", "joint_damping": "N·m·s/rad", "joint_friction": "N·m"}


@dataclass(frozen=True)
class PlantOptions:
    """The plant's engine and its mismatch from the nominal URDF.

    Attributes:
        engine: ``"pinocchio"`` (ABA, the default) or ``"mujoco"``.
        armature: Reflected rotor inertia added on each joint's diagonal of M [kg·m²]: one number
            for all joints or one per joint; None: the URDF's (none).
        joint_damping: Viscous damping [N·m·s/rad] in place of the URDF's, one or one per joint.
        joint_friction: Dry friction (MuJoCo's frictionloss) [N·m] in place of the URDF's.
        mass_scale: Every link's mass and inertia multiplied by this (1: the URDF's).
        contacts: A ground plane and the URDF's collision geometry colliding (MuJoCo only).
    """

    engine: str = "pinocchio"
    armature: float | tuple[float, ...] | None = None
    joint_damping: float | tuple[float, ...] | None = None
    joint_friction: float | tuple[float, ...] | None = None
    mass_scale: float = 1.0
    contacts: bool = False

    @property
    def mismatched(self) -> bool:
        """Whether the plant is asked to differ from the nominal URDF (an armature of 0 is the
        URDF's: it has none)."""
        return bool(self._asked())

    def _asked(self) -> list[str]:
        armature = self.armature is not None and bool(np.any(np.asarray(self.armature) != 0))
        asked = ["armature"] if armature else []
        asked += [
            name for name in ("joint_damping", "joint_friction") if getattr(self, name) is not None
        ]
        return asked + (["mass_scale"] if self.mass_scale != 1.0 else [])

    def check(self) -> PlantOptions:
        """These options, checked (not yet against an arm: :meth:`per_joint` is).

        Raises:
            ConfigurationError: an unknown engine, a negative or non-finite value, contacts that
                are not a bool, a mismatch or contacts asked of the Pinocchio plant.
        """
        if self.engine not in ENGINES:
            raise ConfigurationError(
                "plant.engine", f"unknown {shown(self.engine)}; valid: {', '.join(ENGINES)}"
            )
        for name in PER_JOINT:
            value = getattr(self, name)
            if value is not None and np.any(real_vector(value, f"plant.{name}") < 0):
                raise ConfigurationError(f"plant.{name}", f"must be >= 0, got {shown(value)}")
        positive(self.mass_scale, "plant.mass_scale", "")
        if not isinstance(self.contacts, (bool, np.bool_)):  # "no" would be true
            raise ConfigurationError(
                "plant.contacts", f"must be true or false, got {shown(self.contacts)}"
            )
        if self.engine == "pinocchio" and (self.mismatched or self.contacts):
            raise ConfigurationError(
                f"plant.{(self._asked() or ['contacts'])[0]}",
                "is a plant mismatch the Pinocchio plant does not model: add engine = "
                '"mujoco" to [plant] (--plant mujoco)',
            )
        return self

    def per_joint(self, name: str, joint_names) -> np.ndarray | None:
        """The entry ``name`` of :data:`PER_JOINT` as one value per joint, (n,), or None.

        Raises:
            ShapeError: a list of another length than the arm's joints.
        """
        value = getattr(self, name)
        if value is None:
            return None
        values = real_vector(value, f"plant.{name}")
        n = len(joint_names)
        if values.size == 1:
            return np.full(n, float(values[0]))
        if values.size != n:
            raise ShapeError(f"plant.{name}", (n,), values.shape)
        return values

    def to_dict(self) -> dict:
        """A JSON-serialisable description (for the log's metadata)."""
        listed = {k: (list(v) if isinstance(v, (list, tuple)) else v)
                  for k in PER_JOINT if (v := getattr(self, k)) is not None}  # fmt: skip
        return {"engine": self.engine, **listed, "mass_scale": self.mass_scale,
                "contacts": self.contacts}  # fmt: skip
