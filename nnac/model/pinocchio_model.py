"""Building the Pinocchio model of a checked URDF: joints locked, the tool frame found, the visuals."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pinocchio as pin

from nnac.exceptions import FrameNotFoundError, UrdfError
from nnac.model.meshes import absolute_mesh_paths
from nnac.model.urdf import UrdfDescription


def neutral_value(joint) -> float:
    """Where an off-chain joint is locked: 0, or the nearer limit where 0 is outside its range."""
    return float(np.clip(0.0, joint.lower, joint.upper))


def frame_id(model: pin.Model, name: str) -> int:
    """The id of frame ``name``, preferring the link where a link and a joint share the name."""
    for kind in (pin.FrameType.BODY, pin.FrameType.FIXED_JOINT, pin.FrameType.JOINT):
        if model.existFrame(name, kind):
            return model.getFrameId(name, kind)
    if model.existFrame(name):
        return model.getFrameId(name)
    raise FrameNotFoundError(name, [f.name for f in model.frames])


def locking(full: pin.Model, locked: Mapping[str, float]) -> tuple[list[int], np.ndarray]:
    """The joint ids to lock and the reference configuration holding them at their values."""
    reference = pin.neutral(full)
    ids = []
    for joint, value in locked.items():
        joint_id = full.getJointId(joint)
        reference[full.idx_qs[joint_id]] = value
        ids.append(joint_id)
    return sorted(ids), reference


def build_model(description: UrdfDescription, locked: Mapping[str, float]):
    """The (reduced) Pinocchio model of ``description`` with ``locked`` joints fixed, and its data.

    Raises:
        UrdfError: where Pinocchio cannot build the model.
    """
    try:
        full = pin.buildModelFromXML(description.xml)
    except Exception as error:  # Pinocchio raises bare ValueError/RuntimeError
        raise UrdfError(f"Pinocchio cannot build the model: {error}", description.path) from None
    model = pin.buildReducedModel(full, *locking(full, locked)) if locked else full
    return model, model.createData()


def build_visual_geometry(
    description: UrdfDescription, package_dirs: tuple[Path, ...], locked: Mapping[str, float]
) -> pin.GeometryModel:
    """The URDF's visual geometry for the reduced model, meshes resolved to absolute paths.

    Raises:
        UrdfError: for a mesh that cannot be found, or geometry Pinocchio cannot read.
    """
    return build_geometry(description, package_dirs, locked, pin.GeometryType.VISUAL)


def build_geometry(
    description: UrdfDescription,
    package_dirs: tuple[Path, ...],
    locked: Mapping[str, float],
    kind: pin.GeometryType,
) -> pin.GeometryModel:
    """The URDF's ``kind`` geometry (visual or collision) for the reduced model, meshes resolved to
    absolute paths; a locked joint's links are carried by the joint it is locked to.

    Raises:
        UrdfError: for a mesh that cannot be found, or geometry Pinocchio cannot read.
    """
    xml = absolute_mesh_paths(description, package_dirs)
    what = "visual" if kind == pin.GeometryType.VISUAL else "collision"
    try:
        full = pin.buildModelFromXML(xml)
        geometry = pin.buildGeomFromUrdfString(full, xml, kind)
    except Exception as error:  # Pinocchio raises bare ValueError/RuntimeError
        raise UrdfError(
            f"Pinocchio cannot read the {what} geometry: {error}", description.path
        ) from None
    if locked:
        _, geometry = pin.buildReducedModel(full, geometry, *locking(full, locked))
    return geometry
