"""The arm's URDF loaded into MuJoCo, as nnac loads it into Pinocchio: same joints, same frames.

MuJoCo's URDF reader has traps that change the arm without a word (DESIGN.md §11, mujoco #1432 and
#1569), each closed here:

* by default it fuses the fixed frames (the tool frame disappears) and drops the visuals: the
  compiler is told ``fusestatic="false" discardvisual="false"`` inside the URDF itself, which is the
  only place the reader looks before it parses;
* it strips the folders of mesh paths and does not resolve ``package://``: every mesh is first
  resolved by nnac (:func:`nnac.model.meshes.resolve_mesh_uri`) and its absolute path written
  into the spec; geoms of formats MuJoCo has no decoder for (Collada ``.dae``), and meshes that
  cannot be found (where contacts are not asked), are removed — they carry no mass (inertias come
  from the URDF's ``<inertial>``, never from geometry);
* continuous joints (unbounded revolute in nnac's text) would get a ±10¹⁰ range: they are made
  unlimited;
* MuJoCo refuses an inertia that is not positive definite or breaks the triangle inequality, which
  Pinocchio simulates as given: such an inertia is moved to the nearest one MuJoCo takes (principal
  moments raised, the axes kept) and the link named in :attr:`MujocoArm.adjusted_links`; the
  load-time cross-check (:mod:`nnac.sim.mujoco_check`) then says whether that changed the arm;
* mimic joints become equality constraints, which Pinocchio's model has not: they are removed;
* joints nnac locks (off the base→tool chain, or asked) are removed from the spec with their body
  turned to the locked value, so that MuJoCo's q is nnac's q, joint by joint (:class:`JointMap`).

Gravity is Pinocchio's. MuJoCo's reset of an unstable state is off: a diverging run ends as
diverged, as on the Pinocchio plant, not at q = 0. Contacts are off unless asked; then a ground plane is added at z = 0 and
the URDF's collision geometry collides with it and with itself.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from nnac.exceptions import UrdfError
from nnac.model.meshes import resolve_mesh_uri
from nnac.model.robot import Robot
from nnac.model.urdf import UNBOUNDED_LIMIT

#: The mesh formats MuJoCo decodes itself (compared lower-case).
DECODED_MESHES = (".stl", ".obj", ".msh")
#: The smallest principal moment given to a link whose inertia MuJoCo would refuse [kg·m²], and
#: the smallest mass (MuJoCo refuses a massless moving link, which Pinocchio takes) [kg].
MOMENT_FLOOR, MASS_FLOOR = 1e-14, 1e-12
#: MuJoCo's integrators by the name nnac uses for them.
MUJOCO_INTEGRATORS = {
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "euler": mujoco.mjtIntegrator.mjINT_EULER,
    "rk4": mujoco.mjtIntegrator.mjINT_RK4,
}


@dataclass(frozen=True)
class JointMap:
    """Where each of nnac's joints is in MuJoCo's state, in nnac's joint order.

    Attributes:
        names: nnac's joint names, (n,).
        qpos: MuJoCo's ``qpos`` address of each, (n,) int.  dof: its ``qvel``/force address, (n,).
    """

    names: tuple[str, ...]
    qpos: np.ndarray
    dof: np.ndarray


@dataclass(frozen=True)
class MujocoArm:
    """The compiled arm and what was changed to load it.

    Attributes:
        model: The compiled ``mujoco.MjModel``.  joints: nnac's joints in it.
        tool_body: The body id of the tool frame (kept as a body of its own).
        dropped_meshes: Mesh files MuJoCo cannot decode or nnac cannot find, whose geoms were
            removed.
        adjusted_links: Links whose inertia was moved to one MuJoCo accepts.
    """

    model: object
    joints: JointMap
    tool_body: int
    dropped_meshes: tuple[str, ...]
    adjusted_links: tuple[str, ...]


def _accepted_inertia(six: np.ndarray) -> np.ndarray | None:
    """The nearest inertia (ixx, iyy, izz, ixy, ixz, iyz) [kg·m²] MuJoCo accepts — principal
    moments at least :data:`MOMENT_FLOOR` and satisfying A + B ≥ C — or None where it is one."""
    xx, yy, zz, xy, xz, yz = six
    tensor = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    moments, axes = np.linalg.eigh(tensor)
    fixed = np.maximum(moments, MOMENT_FLOOR)
    short = fixed[2] - fixed[0] - fixed[1]
    if short > 0:  # the two smaller moments raised evenly until A + B = C
        fixed[:2] += 0.5 * short * (1 + 1e-9)
    if np.array_equal(fixed, moments):
        return None
    new = axes @ np.diag(fixed) @ axes.T
    return np.array([new[0, 0], new[1, 1], new[2, 2], new[0, 1], new[0, 2], new[1, 2]])


def _accept_inertias(spec) -> tuple[str, ...]:
    """Move every inertia MuJoCo would refuse to the nearest it accepts; the links changed."""
    changed = []
    for body in spec.bodies:
        six = np.asarray(body.fullinertia, dtype=float)
        if not body.explicitinertial or not np.all(np.isfinite(six)):
            continue
        new = _accepted_inertia(six)
        if new is not None:
            body.fullinertia = new
            changed.append(body.name)
    return tuple(changed)


def _moves(body) -> bool:
    """Whether a joint (left after locking) moves ``body``: its own or an ancestor's."""
    while body is not None and body.name != "world":
        if len(body.joints):
            return True
        body = body.parent
    return False


def _urdf_text(robot: Robot, contacts: bool) -> tuple[str, list[Path], list[str]]:
    """nnac's URDF text with absolute mesh paths and MuJoCo's compiler told to keep every frame
    and visual, and never to take inertia from geometry; the mesh files resolved, and the meshes
    that could not be, whose visuals (and, without contacts, collision shapes) were left out — the
    dynamics need neither.

    Raises:
        UrdfError: a collision mesh that cannot be found, where contacts are asked.
    """
    description = robot.description
    root = ET.fromstring(description.xml)
    resolved, missing = [], []
    for link in root.findall("link"):
        for kind in ("visual", "collision"):
            for element in link.findall(kind):
                for mesh in element.findall("geometry/mesh"):
                    uri = mesh.get("filename", "")
                    try:
                        path = resolve_mesh_uri(uri, description.path, robot.package_dirs)
                    except UrdfError:
                        if contacts and kind == "collision":
                            raise
                        link.remove(element)
                        missing.append(uri)
                        continue
                    mesh.set("filename", str(path))
                    resolved.append(path)
    for old in root.findall("mujoco"):
        root.remove(old)  # a file's own <mujoco> block would override these
    extension = ET.SubElement(root, "mujoco")
    ET.SubElement(extension, "compiler", fusestatic="false", discardvisual="false",
                  inertiafromgeom="false", balanceinertia="false", strippath="false",
                  angle="radian", boundmass=repr(MASS_FLOOR), boundinertia=repr(MOMENT_FLOOR))  # fmt: skip
    return ET.tostring(root, encoding="unicode"), resolved, missing


def _place_meshes(spec, robot: Robot, files: list[Path]) -> tuple[str, ...]:
    """Write each mesh's resolved absolute path into the spec; drop the geoms of undecodable
    formats. Returns the dropped files."""
    by_path = {str(path): path for path in files}
    names: dict[str, set[Path]] = {}
    for path in files:
        names.setdefault(path.name, set()).add(path)
    # by its file's name only where that name is one file's: two folders' x.stl are two meshes
    by_name = {name: paths.pop() for name, paths in names.items() if len(paths) == 1}
    dropped, undecodable = [], set()
    for mesh in list(spec.meshes):
        path = by_path.get(mesh.file) or by_name.get(Path(mesh.file).name)
        if path is None:  # what MuJoCo made of a path nnac resolved: refuse, never guess
            raise UrdfError(f"MuJoCo reads mesh {mesh.file!r}, which nnac did not resolve",
                            robot.description.path, mesh.file)  # fmt: skip
        if path.suffix.lower() not in DECODED_MESHES:
            undecodable.add(mesh.name)
            dropped.append(str(path))
            spec.delete(mesh)
            continue
        mesh.file = str(path)
    for geom in list(spec.geoms):
        if geom.type == mujoco.mjtGeom.mjGEOM_MESH and geom.meshname in undecodable:
            spec.delete(geom)
    return tuple(sorted(set(dropped)))


def _lock(spec, joint, value: float) -> None:
    """Remove ``joint`` from the spec, its body held where the joint's value puts it."""
    body = joint.parent
    axis = np.asarray(joint.axis, dtype=float)
    axis = axis / np.linalg.norm(axis)
    point = np.asarray(joint.pos, dtype=float)
    position, turn = np.asarray(body.pos, dtype=float), np.asarray(body.quat, dtype=float)
    rotation = np.zeros(9)
    mujoco.mju_quat2Mat(rotation, turn)
    if joint.type == mujoco.mjtJoint.mjJNT_SLIDE:
        body.pos = position + rotation.reshape(3, 3) @ (axis * value)
    else:  # x_parent = p_b + R_b (c + R_a (x − c)): the body frame turned about the joint axis
        turn_a = np.zeros(4)
        mujoco.mju_axisAngle2Quat(turn_a, axis, value)
        moved = np.zeros(9)
        mujoco.mju_quat2Mat(moved, turn_a)
        body.pos = position + rotation.reshape(3, 3) @ (point - moved.reshape(3, 3) @ point)
        combined = np.zeros(4)
        mujoco.mju_mulQuat(combined, turn, turn_a)
        body.quat = combined
    spec.delete(joint)


def load_mujoco_arm(robot: Robot, *, timestep: float, integrator: str, contacts: bool = False,
                    joint_limits: bool = True, payload: bool = False) -> MujocoArm:  # fmt: skip
    """The arm of ``robot``'s URDF compiled by MuJoCo (see the module docstring).

    Args:
        robot: The arm (its URDF, its locked joints, its package folders).
        timestep: MuJoCo's step [s] (the control period over the substeps).
        integrator: A key of :data:`MUJOCO_INTEGRATORS`.
        contacts: A ground plane at z = 0 and the collision geometry colliding.
        joint_limits: MuJoCo's joint limits (soft constraints) on the URDF's ranges; False: none.
        payload: A massless body ``nnac_payload`` at the tool frame, whose mass a payload sets.

    Raises:
        UrdfError: MuJoCo cannot read or compile the URDF (its message and the file named), or its
            joints are not nnac's.
    """
    try:
        text, files, missing = _urdf_text(robot, contacts)
        spec = mujoco.MjSpec.from_string(text)
    except UrdfError:
        raise
    except Exception as error:  # MuJoCo raises a bare ValueError with its parser's message
        raise UrdfError(f"MuJoCo cannot read the URDF: {error}", robot.description.path) from None
    dropped = (*_place_meshes(spec, robot, files), *missing)
    adjusted = _accept_inertias(spec)
    for equality in list(spec.equalities):
        spec.delete(equality)
    locked = robot.locked_joints | robot.auto_locked
    for joint in list(spec.joints):
        if joint.name in locked:
            _lock(spec, joint, locked[joint.name])
        elif not joint_limits or abs(joint.range[1]) >= UNBOUNDED_LIMIT:
            joint.limited = mujoco.mjtLimited.mjLIMITED_FALSE
    # only the moving links' inertias are the user's concern (a base's fixed parts carry no joint)
    adjusted = tuple(name for name in adjusted if _moves(spec.body(name)))
    tool_link = robot.description.link_of_frame(robot.tool_frame)
    if payload:
        spec.body(tool_link).add_body(name="nnac_payload", mass=0.0, inertia=[0.0, 0.0, 0.0],
                                      explicitinertial=True)  # fmt: skip
    gravity = robot.model.gravity.linear
    spec.option.gravity = np.asarray(gravity, dtype=float)
    spec.option.timestep = float(timestep)
    spec.option.integrator = MUJOCO_INTEGRATORS[integrator]
    # MuJoCo resets an unstable state to q = 0 and goes on; the loop must see the NaN and stop
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_AUTORESET
    if contacts:
        spec.worldbody.add_geom(name="nnac_ground", type=mujoco.mjtGeom.mjGEOM_PLANE,
                                size=[0.0, 0.0, 1.0])  # fmt: skip
    else:
        spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    try:
        model = spec.compile()
    except Exception as error:
        raise UrdfError(
            f"MuJoCo cannot compile the URDF: {error}", robot.description.path
        ) from None
    joints = _joint_map(model, robot)
    tool = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, tool_link)
    return MujocoArm(model, joints, int(tool), dropped, adjusted)


def _joint_map(model, robot: Robot) -> JointMap:
    """nnac's joints in MuJoCo's model, checked one to one (same names, one coordinate each)."""
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(model.njnt)]
    if sorted(names) != sorted(robot.joint_names):
        raise UrdfError(f"MuJoCo's joints {names} are not nnac's {list(robot.joint_names)}",
                        robot.description.path)  # fmt: skip
    one = (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE)
    for j, name in enumerate(names):
        if int(model.jnt_type[j]) not in (int(kind) for kind in one):
            raise UrdfError(f"MuJoCo made joint {name!r} of type {model.jnt_type[j]}, not a "
                            "hinge or slide", robot.description.path, name)  # fmt: skip
    ids = [names.index(name) for name in robot.joint_names]
    return JointMap(tuple(robot.joint_names), np.array(model.jnt_qposadr[ids], dtype=int),
                    np.array(model.jnt_dofadr[ids], dtype=int))  # fmt: skip
