"""Limits and physical checks on a URDF file, made before Pinocchio or yourdfpy read it.

A hostile or broken file must get a one-line :class:`UrdfError` naming the file, the element and
what is wrong, not a hang, a memory blow-up or a plant whose dynamics are NaN:

* **Size**: at most :data:`MAX_URDF_BYTES` bytes (checked before the file is read), at most
  :data:`MAX_JOINTS` joints and :data:`MAX_LINKS` links (checked before the joints are parsed: a
  1000-link chain takes about 24 GB in Pinocchio and yourdfpy), elements nested at most
  :data:`MAX_DEPTH` deep, and no document type declaration (``<!DOCTYPE``, ``<!ENTITY``): no URDF
  needs one, and entities are how an XML file grows in the parser or pulls in other files.
* **Loops**: links that the root does not reach lie on a loop of joints; the loop is named.
* **Inertia** (:func:`check_inertials`): every ``<inertial>`` has a finite mass ≥ 0 and six finite
  moments. On a link that moves (one with a movable joint between it and the root), the mass is > 0
  unless the whole tensor is zero (a massless marker link, like a link without ``<inertial>``), and
  the tensor is positive semidefinite within :data:`INERTIA_REL_TOL` / :data:`INERTIA_ABS_TOL`: the
  point masses and thin rods of real files (a zero moment) pass, a negative moment does not. The
  triangle inequality of the principal moments (I1 + I2 ≥ I3), which no rigid body breaks but a
  simulation survives, only gets an :class:`NnacWarning`: three example-robot-data arms break it by
  20–80 %.
* **Joints** (:func:`check_joint_geometry`): finite origins; a movable joint's axis three finite
  numbers of norm ≥ :data:`AXIS_MIN_NORM` (Pinocchio normalises any other axis itself).
* **Chain** (:func:`check_chain`, once the tool frame is known): no ``<mimic>`` joint on it (nnac
  does not model them; off the chain they are locked like any other joint), and, in a file that
  gives masses at all, its last movable joint moves some mass (else M(q) is singular and the
  plant's accelerations are NaN). A file without any mass is a kinematic description and loads.
"""

from __future__ import annotations

import math
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from nnac.exceptions import NnacWarning, UrdfError
from nnac.model.urdf_joint import UrdfJoint

#: Largest URDF file nnac reads [bytes]; real arms are 4–150 kB (meshes are separate files).
MAX_URDF_BYTES = 50_000_000
#: Most joints a URDF may have: twice tiago_dual's 129, the most in example-robot-data. Pinocchio's
#: model of a serial chain grows about as n³ (measured: 128 joints 0.13 GB, 256 joints 1 GB).
MAX_JOINTS = 256
#: Most links a URDF may have (a tree of MAX_JOINTS joints has one link more).
MAX_LINKS = MAX_JOINTS + 1
#: Deepest nesting of XML elements accepted; a URDF needs about 6 (robot/link/visual/geometry/mesh).
MAX_DEPTH = 64
#: Relative tolerance on a negative principal moment or a broken triangle inequality.
INERTIA_REL_TOL = 1e-6
#: Absolute tolerance on the same [kg·m²]: files carry rounding noise of 1e-18 on zero moments.
INERTIA_ABS_TOL = 1e-12
#: Shortest movable joint axis accepted before Pinocchio normalises it [1].
AXIS_MIN_NORM = 1e-6
_MOVABLE = ("revolute", "continuous", "prismatic")


def check_byte_size(size: int, path: Path | None) -> None:
    """Refuse a URDF of more than :data:`MAX_URDF_BYTES` bytes (``size`` [bytes])."""
    if size > MAX_URDF_BYTES:
        raise UrdfError(
            f"the URDF is {size / 1e6:.1f} MB, more than the {MAX_URDF_BYTES / 1e6:g} MB nnac "
            "reads (meshes belong in separate files)",
            path,
        )


def refuse_dtd(text: str, path: Path | None) -> None:
    """Refuse a document type declaration: entities can expand or read files in the parsers."""
    for token in ("<!DOCTYPE", "<!ENTITY"):
        if token in text:
            raise UrdfError(
                f"the file contains {token}: URDF needs no document type or entities, and nnac "
                "reads none",
                path,
                token,
            )


def check_counts(root: ET.Element, path: Path | None) -> None:
    """Refuse more than :data:`MAX_JOINTS` joints or :data:`MAX_LINKS` links, or elements nested
    deeper than :data:`MAX_DEPTH`, before any work that grows with the model."""
    for tag, limit in (("joint", MAX_JOINTS), ("link", MAX_LINKS)):
        count = len(root.findall(tag))
        if count > limit:
            raise UrdfError(
                f"the file has {count} <{tag}> elements, more than the {limit} nnac accepts",
                path,
                tag,
            )
    stack = [(root, 1)]  # iterative: serialising or freeing a deep tree recurses
    while stack:
        element, depth = stack.pop()
        if depth > MAX_DEPTH:
            raise UrdfError(
                f"the file nests elements more than {MAX_DEPTH} deep (at <{element.tag}>)",
                path,
                element.tag,
            )
        stack.extend((child, depth + 1) for child in element)


def refuse_loops(
    links: tuple[str, ...], joints: Mapping[str, UrdfJoint], root: str | None, path: Path | None
) -> None:
    """Refuse links that ``root`` does not reach, naming the loop of joints they lie on or below.

    Expects each link to have at most one parent joint (so walking up from a link either reaches
    the root or comes back to a link already seen). O(links + joints); ``root`` None: there is none.
    """
    children: dict[str, list[str]] = {}
    for joint in joints.values():
        children.setdefault(joint.parent, []).append(joint.child)
    reached = set() if root is None else {root}
    stack = list(reached)
    while stack:
        for child in children.get(stack.pop(), ()):
            if child not in reached:
                reached.add(child)
                stack.append(child)
    if len(reached) == len(links):
        return
    by_child = {joint.child: joint for joint in joints.values()}
    link = next(link for link in links if link not in reached)
    seen: dict[str, int] = {}
    walk: list[UrdfJoint] = []
    while link not in seen:  # every unreached link has a parent, itself unreached
        seen[link] = len(walk)
        walk.append(by_child[link])
        link = walk[-1].parent
    loop = walk[seen[link] :][::-1]
    route = " → ".join(repr(j.parent) for j in loop) + f" → {loop[0].parent!r}"
    raise UrdfError(
        f"{'joints' if len(loop) > 1 else 'joint'} {', '.join(repr(j.name) for j in loop)} "
        f"{'form' if len(loop) > 1 else 'forms'} a loop of links ({route}) that the root does "
        "not reach: a URDF must be a tree",
        path,
        loop[0].name,
    )


def moving_links(joints: Mapping[str, UrdfJoint], root: str) -> set[str]:
    """The links with at least one movable joint between them and ``root`` (they carry dynamics)."""
    children: dict[str, list[UrdfJoint]] = {}
    for joint in joints.values():
        children.setdefault(joint.parent, []).append(joint)
    moving: set[str] = set()
    stack = [(root, False)]
    while stack:
        link, moves = stack.pop()
        if moves:
            moving.add(link)
        stack.extend((j.child, moves or j.movable) for j in children.get(link, ()))
    return moving


def _numbers(text: str | None, count: int, what: str, path: Path | None, element: str):
    try:
        values = [float(v) for v in (text or "").split()]
    except ValueError:
        values = []
    if text is None:
        raise UrdfError(f"{what} is missing", path, element)
    if len(values) != count or not all(math.isfinite(v) for v in values):
        expected = "a finite number" if count == 1 else f"{count} finite numbers"
        raise UrdfError(f"{what} is {text!r}, not {expected}", path, element)
    return values


def check_inertials(root: ET.Element, moving: set[str], path: Path | None) -> dict[str, float]:
    """Check every link's ``<inertial>`` (see the module docstring); return link → mass [kg].

    A link without ``<inertial>``, or with mass 0 and a zero tensor, has mass 0 in the result.
    """
    masses: dict[str, float] = {}
    unphysical: list[str] = []
    for element in root.findall("link"):
        link = element.get("name", "")
        inertial = element.find("inertial")
        masses[link] = 0.0
        if inertial is None:
            continue
        where = f"link {link!r}"
        origin = inertial.find("origin")
        if origin is not None:
            for key in ("xyz", "rpy"):
                _numbers(origin.get(key, "0 0 0"), 3, f"{where} inertial origin {key}", path, link)
        mass_element, tensor_element = inertial.find("mass"), inertial.find("inertia")
        if mass_element is None or tensor_element is None:
            raise UrdfError(f"{where} has an <inertial> without <mass> or <inertia>", path, link)
        (mass,) = _numbers(mass_element.get("value"), 1, f"{where} mass", path, link)
        if mass < 0:
            raise UrdfError(f"{where} has a negative mass {mass:g} kg", path, link)
        moments = {
            key: _numbers(tensor_element.get(key), 1, f"{where} inertia {key}", path, link)[0]
            for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
        }
        masses[link] = mass
        if link in moving and _unphysical(where, mass, moments, path, link):
            unphysical.append(link)
    if unphysical:
        warnings.warn(
            f"{path or 'URDF'}: the inertia of link{'s' if len(unphysical) > 1 else ''} "
            f"{', '.join(map(repr, unphysical))} breaks the triangle inequality I1 + I2 >= I3 "
            "of principal moments, which no rigid body does; simulated as given",
            NnacWarning,
            stacklevel=4,
        )
    return masses


def _unphysical(where: str, mass: float, m: dict[str, float], path: Path | None, link: str):
    """Refuse an impossible tensor; True where only the triangle inequality fails."""
    tensor = np.array(
        [
            [m["ixx"], m["ixy"], m["ixz"]],
            [m["ixy"], m["iyy"], m["iyz"]],
            [m["ixz"], m["iyz"], m["izz"]],
        ]
    )
    principal = np.linalg.eigvalsh(tensor)  # ascending [kg·m²]
    tolerance = max(INERTIA_REL_TOL * float(np.abs(principal).max()), INERTIA_ABS_TOL)
    if mass == 0:
        if np.any(tensor != 0):
            raise UrdfError(f"{where} has mass 0 but a non-zero inertia tensor", path, link)
        return False
    if principal[0] < -tolerance:
        raise UrdfError(
            f"{where} has an inertia tensor that is not positive semidefinite (principal "
            f"moments {', '.join(f'{v:.3g}' for v in principal)} kg·m²)",
            path,
            link,
        )
    return bool(principal[0] + principal[1] < principal[2] - tolerance)


def check_joint_geometry(root: ET.Element, path: Path | None) -> None:
    """Refuse non-finite joint origins and a movable joint's malformed, non-finite or zero axis."""
    for element in root.findall("joint"):
        name = element.get("name", "")
        origin = element.find("origin")
        if origin is not None:
            for key in ("xyz", "rpy"):
                _numbers(origin.get(key, "0 0 0"), 3, f"joint {name!r} origin {key}", path, name)
        axis = element.find("axis")
        if element.get("type") not in _MOVABLE or axis is None:
            continue  # URDF's default axis is (1, 0, 0)
        vector = _numbers(axis.get("xyz"), 3, f"joint {name!r} axis", path, name)
        if math.hypot(*vector) < AXIS_MIN_NORM:
            raise UrdfError(
                f"joint {name!r} has a zero axis {axis.get('xyz')!r}: a movable joint needs a "
                "direction",
                path,
                name,
            )


def check_chain(
    joints: Mapping[str, UrdfJoint],
    link_masses: Mapping[str, float],
    path: Path | None,
    chain: tuple[str, ...],
    frame: str,
) -> None:
    """Refuse a chain to ``frame`` that nnac cannot simulate: a mimic joint on it, or no mass moved.

    ``joints`` and ``link_masses`` [kg] are the file's (:class:`nnac.model.urdf.UrdfDescription`);
    ``chain``: the joint names from the root to ``frame`` (:meth:`UrdfDescription.chain_to`).
    """
    for name in chain:
        if joints[name].movable and joints[name].mimics is not None:
            raise UrdfError(
                f"joint {name!r} on the chain to {frame!r} mimics joint {joints[name].mimics!r}: "
                "nnac does not model <mimic> joints (off the chain they are locked)",
                path,
                name,
            )
    movable = [name for name in chain if joints[name].movable]
    # a file without any mass is a kinematic description (fixtures, FK only): nothing to refuse
    if not movable or not any(link_masses.values()):
        return
    last = joints[movable[-1]]
    children: dict[str, list[str]] = {}
    for joint in joints.values():
        children.setdefault(joint.parent, []).append(joint.child)
    stack, mass = [last.child], 0.0
    while stack:
        link = stack.pop()
        mass += link_masses.get(link, 0.0)
        stack.extend(children.get(link, ()))
    if mass == 0:
        raise UrdfError(
            f"joint {last.name!r}, the last movable joint before {frame!r}, moves no mass: link "
            f"{last.child!r} and the links beyond it have no <inertial> (or mass 0), so the joint "
            "inertia M(q) is singular",
            path,
            last.name,
        )


__all__ = [
    "AXIS_MIN_NORM",
    "INERTIA_ABS_TOL",
    "INERTIA_REL_TOL",
    "MAX_DEPTH",
    "MAX_JOINTS",
    "MAX_LINKS",
    "MAX_URDF_BYTES",
    "check_byte_size",
    "check_chain",
    "check_counts",
    "check_inertials",
    "check_joint_geometry",
    "moving_links",
    "refuse_dtd",
    "refuse_loops",
]
