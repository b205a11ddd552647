"""Reading and checking URDF files before Pinocchio sees them.

Pinocchio's URDF parser reports few problems clearly: a missing link or a broken chain surfaces as a
generic ``ValueError`` or a crash deep in the model. This module reads the file twice, once with the
standard XML parser (syntax, with line numbers) and once with yourdfpy (an independent URDF reader),
checks the kinematic tree (one root, every parent and child link defined, each link with one parent,
no loop, no floating or planar joints), and works out the serial chain from the root link to a tool
frame. Size limits and the physical checks (masses, inertias, axes) are in :mod:`nnac.model.urdf_checks`.

Continuous joints are rewritten as revolute joints with unbounded limits before Pinocchio loads the
model: Pinocchio would represent them by (cos q, sin q), nq = 2 per joint, which breaks the one angle per
joint that the controller, the criteria and the log assume. The angle then simply winds, as it does on a
real continuous joint.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from nnac._stages import staged
from nnac.checks import checked_path, shown
from nnac.exceptions import FrameNotFoundError, UrdfError
from nnac.model import urdf_checks
from nnac.model.urdf_joint import MOVABLE_JOINT_TYPES, UrdfJoint

#: Joint types that make the model something other than a fixed-base serial arm.
REFUSED_JOINT_TYPES = ("floating", "planar")
#: Limit used for continuous joints rewritten as revolute [rad].
UNBOUNDED_LIMIT = 1.0e10


@dataclass(frozen=True)
class UrdfDescription:
    """A URDF file that passed the checks of :func:`read_urdf`.

    Attributes:
        path: The file, or None where the URDF came as a string.
        name: The robot's name attribute.
        xml: The text Pinocchio loads: the file with continuous joints made revolute.
        root_link: The one link that is nobody's child (Pinocchio's world frame).
        links: All link names, in file order.
        joints: All joints, by name, in file order.
        link_masses: Link name → mass [kg], 0 for a link without ``<inertial>``.
    """

    path: Path | None
    name: str
    xml: str
    root_link: str
    links: tuple[str, ...]
    joints: dict[str, UrdfJoint]
    link_masses: Mapping[str, float] = field(default_factory=dict)

    @property
    def frame_names(self) -> tuple[str, ...]:
        """Every name that can serve as a tool frame: links and joints."""
        return self.links + tuple(self.joints)

    @property
    def movable_joints(self) -> tuple[str, ...]:
        """The names of the joints that add a coordinate, in file order."""
        return tuple(name for name, joint in self.joints.items() if joint.movable)

    @property
    def continuous_joints(self) -> tuple[str, ...]:
        """The joints that were continuous in the file (rewritten as unbounded revolute)."""
        return tuple(name for name, joint in self.joints.items() if joint.type == "continuous")

    def leaf_links(self) -> tuple[str, ...]:
        """Links with no child joint: the candidates for a tool frame."""
        parents = {joint.parent for joint in self.joints.values()}
        return tuple(link for link in self.links if link not in parents)

    def link_of_frame(self, frame: str) -> str:
        """The link a frame is attached to: the link itself, or a joint's child link.

        Raises:
            FrameNotFoundError: if ``frame`` is neither a link nor a joint of the file.
        """
        if frame in self.links:
            return frame
        if frame in self.joints:
            return self.joints[frame].child
        raise FrameNotFoundError(frame, self.frame_names, self.path)

    def chain_to(self, frame: str) -> tuple[str, ...]:
        """The joints on the path from the root link to ``frame``, root first (fixed ones included).

        Raises:
            FrameNotFoundError: if ``frame`` does not exist.
            UrdfError: if the chain holds a mimic joint or moves no mass
                (:func:`nnac.model.urdf_checks.check_chain`).
        """
        link = self.link_of_frame(frame)
        by_child = {joint.child: joint for joint in self.joints.values()}
        chain: list[str] = []
        if frame in self.joints:
            chain.append(frame)
            link = self.joints[frame].parent
        # bounded, so that a description built by hand around a loop cannot hang here
        while link != self.root_link and link in by_child and len(chain) <= len(self.joints):
            chain.append(by_child[link].name)
            link = by_child[link].parent
        if link != self.root_link:
            raise UrdfError(
                f"no path from {shown(self.root_link)} to {shown(frame)}", self.path, frame
            )
        chain.reverse()
        urdf_checks.check_chain(self.joints, self.link_masses, self.path, tuple(chain), frame)
        return tuple(chain)

    def default_tool_frame(self) -> str:
        """The tool frame to use when the user names none: the single leaf link of a serial chain.

        Raises:
            UrdfError: if the tree branches, so that the choice would be a guess.
        """
        leaves = self.leaf_links()
        if len(leaves) == 1:
            return leaves[0]
        raise UrdfError(
            "the kinematic tree branches, so there is no single tool frame; name one "
            f"(for example with --tool); leaf links: {', '.join(map(repr, leaves))}",
            self.path,
        )


def _parse_joints(root: ET.Element, path: Path | None) -> dict[str, UrdfJoint]:
    joints: dict[str, UrdfJoint] = {}
    for element in root.findall("joint"):
        name = element.get("name")
        if not name:
            raise UrdfError("a <joint> has no name attribute", path, "joint")
        if name in joints:
            raise UrdfError(f"joint {shown(name)} is defined twice", path, name)
        joint_type = element.get("type", "")
        parent = element.find("parent")
        child = element.find("child")
        if parent is None or child is None or not parent.get("link") or not child.get("link"):
            raise UrdfError(
                f"joint {shown(name)} lacks a <parent link> or <child link>", path, name
            )
        joints[name] = _joint_with_limits(
            element, name, joint_type, parent.get("link"), child.get("link"), path
        )
    return joints


def _joint_with_limits(
    element: ET.Element, name: str, joint_type: str, parent: str, child: str, path: Path | None
) -> UrdfJoint:
    limit = element.find("limit")
    if joint_type in ("revolute", "prismatic") and limit is None:
        raise UrdfError(f"{joint_type} joint {shown(name)} has no <limit> element", path, name)
    values = {}
    for key in ("effort", "lower", "upper"):
        text = None if limit is None else limit.get(key)
        try:
            values[key] = None if text is None else float(text)
        except ValueError:
            raise UrdfError(
                f"joint {shown(name)} has a non-numeric {key} limit {shown(text)}", path, name
            ) from None
        if values[key] is not None and not math.isfinite(values[key]):
            raise UrdfError(
                f"joint {shown(name)} has a non-finite {key} limit {shown(text)}", path, name
            )
    effort = values["effort"]
    effort_given = effort is not None and effort > 0
    lower = -math.inf if values["lower"] is None else values["lower"]
    upper = math.inf if values["upper"] is None else values["upper"]
    if lower > upper:
        raise UrdfError(
            f"joint {shown(name)} has its lower limit {lower:g} above its upper limit {upper:g}",
            path,
            name,
        )
    limits_given = joint_type != "continuous" and lower < upper
    if not limits_given:
        lower, upper = -math.inf, math.inf
    return UrdfJoint(
        name,
        joint_type,
        parent,
        child,
        effort if effort_given else math.inf,
        lower,
        upper,
        effort_given,
        limits_given,
        None if element.find("mimic") is None else element.find("mimic").get("joint", ""),
    )


def _check_tree(links: tuple[str, ...], joints: dict[str, UrdfJoint], path: Path | None) -> str:
    """Check that links and joints form one tree; return its root link."""
    link_set = set(links)
    children: dict[str, str] = {}
    for joint in joints.values():
        if joint.type in REFUSED_JOINT_TYPES:
            raise UrdfError(
                f"joint {shown(joint.name)} is {joint.type}: nnac controls fixed-base serial arms "
                "(a floating base or a planar joint is not one)",
                path,
                joint.name,
            )
        if joint.type not in (*MOVABLE_JOINT_TYPES, "fixed"):
            raise UrdfError(
                f"joint {shown(joint.name)} has unknown type {shown(joint.type)}; URDF types are "
                "revolute, continuous, prismatic, fixed, floating, planar",
                path,
                joint.name,
            )
        if joint.parent == joint.child:
            raise UrdfError(
                f"joint {shown(joint.name)} has link {shown(joint.child)} as both parent and child",
                path,
                joint.name,
            )
        for role, link in (("parent", joint.parent), ("child", joint.child)):
            if link not in link_set:
                raise UrdfError(
                    f"joint {shown(joint.name)} names {role} link {shown(link)}, which is not defined",
                    path,
                    joint.name,
                )
        if joint.child in children:
            raise UrdfError(
                f"link {shown(joint.child)} is the child of two joints, {shown(children[joint.child])} and "
                f"{shown(joint.name)}: a URDF must be a tree",
                path,
                joint.child,
            )
        children[joint.child] = joint.name
    roots = [link for link in links if link not in children]
    if len(roots) > 1:
        raise UrdfError(
            f"the links do not form one tree: {len(roots)} links have no parent "
            f"({', '.join(map(repr, roots))}), so some have no path from the base",
            path,
        )
    # every link has at most one parent: a link the root does not reach is on or below a loop
    urdf_checks.refuse_loops(links, joints, roots[0] if roots else None, path)
    return roots[0]


def _rewrite_continuous(root: ET.Element) -> None:
    for element in root.findall("joint"):
        if element.get("type") != "continuous":
            continue
        element.set("type", "revolute")
        limit = element.find("limit")
        if limit is None:
            limit = ET.SubElement(element, "limit")
        limit.set("lower", repr(-UNBOUNDED_LIMIT))
        limit.set("upper", repr(UNBOUNDED_LIMIT))
        limit.set("effort", limit.get("effort", "0"))
        limit.set("velocity", limit.get("velocity", "0"))


@staged("reading the URDF")
def read_urdf(source: str | Path, *, is_string: bool = False) -> UrdfDescription:
    """Read and check a URDF file (or string) for use as a fixed-base serial arm.

    Args:
        source: A path to a ``.urdf`` file, or the URDF text itself with ``is_string=True``.
        is_string: Treat ``source`` as URDF text rather than a path.

    Returns:
        The checked description, with the text Pinocchio should load.

    Raises:
        UrdfError: missing file, malformed XML (with line and column), a joint naming an undefined
            link, a link with two parents, several roots, a loop, a floating or planar joint, a
            revolute or prismatic joint without limits, and what :mod:`nnac.model.urdf_checks` refuses
            (too large, a DTD, impossible masses and inertias, zero axes).
        ConfigurationError: a path with a control character (:func:`nnac.checks.checked_path`).
    """
    path = None if is_string else checked_path(source, "urdf")
    if path is not None:
        if not path.is_file():
            raise UrdfError("no such URDF file", path)
        urdf_checks.check_byte_size(path.stat().st_size, path)  # before reading it
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as error:
            raise UrdfError(f"cannot read the file as UTF-8 text: {error}", path) from None
    else:
        text = str(source)
        urdf_checks.check_byte_size(len(text.encode("utf-8", "replace")), path)
    urdf_checks.refuse_dtd(text, path)
    try:
        root = ET.fromstring(text)
    except ET.ParseError as error:
        line, column = error.position
        raise UrdfError(f"malformed XML at line {line}, column {column}: {error}", path) from None
    if root.tag != "robot":
        raise UrdfError(f"the root element is <{root.tag}>, not <robot>", path, root.tag)
    urdf_checks.check_counts(root, path)  # before the work that grows with the model
    links = tuple(element.get("name", "") for element in root.findall("link"))
    if not links:
        raise UrdfError("the file defines no <link>", path, "link")
    if "" in links:
        raise UrdfError("a <link> has no name attribute", path, "link")
    duplicates = sorted({link for link in links if links.count(link) > 1})
    if duplicates:
        raise UrdfError(f"link {shown(duplicates[0])} is defined twice", path, duplicates[0])
    joints = _parse_joints(root, path)
    root_link = _check_tree(links, joints, path)
    urdf_checks.check_joint_geometry(root, path)
    masses = urdf_checks.check_inertials(root, urdf_checks.moving_links(joints, root_link), path)
    _cross_read_with_yourdfpy(text, path, links, joints)
    _rewrite_continuous(root)
    return UrdfDescription(
        path=path,
        name=root.get("name", path.stem if path else "robot"),
        xml=ET.tostring(root, encoding="unicode"),
        root_link=root_link,
        links=links,
        joints=joints,
        link_masses=masses,
    )


def _yourdfpy_model(text: str, path: Path | None, *, build_scene_graph: bool):
    import io

    import yourdfpy

    try:
        return yourdfpy.URDF.load(
            io.BytesIO(text.encode("utf-8")),
            build_scene_graph=build_scene_graph,
            load_meshes=False,
            build_collision_scene_graph=False,
            load_collision_meshes=False,
        )
    except Exception as error:  # yourdfpy raises many kinds; all mean the same to the user
        raise UrdfError(f"yourdfpy cannot read the file: {error}", path) from None


def _cross_read_with_yourdfpy(
    text: str, path: Path | None, links: tuple[str, ...], joints: dict[str, UrdfJoint]
) -> None:
    """Read the file with yourdfpy, an independent URDF parser, and compare the structure."""
    model = _yourdfpy_model(text, path, build_scene_graph=False)
    their_links = tuple(link.name for link in model.robot.links)
    their_joints = {
        joint.name: (joint.type, joint.parent, joint.child) for joint in model.robot.joints
    }
    ours = {name: (joint.type, joint.parent, joint.child) for name, joint in joints.items()}
    if their_links != links or their_joints != ours:
        raise UrdfError("the two URDF readers disagree on the file's links and joints", path)


def yourdfpy_tool_position(
    description: UrdfDescription, joint_values: dict[str, float], frame: str
) -> np.ndarray:
    """Position of ``frame`` in the root link's frame computed by yourdfpy [m], shape (3,).

    An independent forward kinematics for cross-checking Pinocchio. Joints missing from
    ``joint_values`` are at zero.
    """
    source = description.path.read_text(encoding="utf-8") if description.path else description.xml
    model = _yourdfpy_model(source, description.path, build_scene_graph=True)
    configuration = np.array([joint_values.get(name, 0.0) for name in model.actuated_joint_names])
    model.update_cfg(configuration)
    link = description.link_of_frame(frame)
    transform = model.get_transform(frame_to=link, frame_from=description.root_link)
    return np.asarray(transform[:3, 3], dtype=float)


__all__ = ["UrdfDescription", "UrdfJoint", "read_urdf", "yourdfpy_tool_position"]
