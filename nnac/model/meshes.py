"""Where a URDF's meshes are: ``package://``, ``file://`` and relative URIs resolved to files."""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

from nnac.checks import shown
from nnac.exceptions import UrdfError
from nnac.model.urdf import UrdfDescription

#: The mesh formats a URDF's visuals may name (what Pinocchio's loaders read).
MESH_SUFFIXES = (".stl", ".dae", ".obj", ".ply", ".mesh", ".glb", ".gltf")


def resolve_mesh_uri(uri: str, urdf_path: Path | None, package_dirs: tuple[Path, ...] = ()) -> Path:
    """The file a URDF ``<mesh filename>`` points at, never outside the folder the URI names.

    * ``package://NAME/rest``: ``DIR/NAME/rest`` for each of ``package_dirs``, then the URDF file's
      ancestors: an ancestor folder called NAME (a ROS package), or ``ANCESTOR/NAME/rest``. The file
      must lie inside that package folder (NAME itself a plain folder name).
    * ``file:///abs/path`` or an absolute path: that path, which must lie inside the URDF file's
      folder (or its subfolders).
    * a relative path: relative to the URDF file's folder, and inside it.

    Only mesh files (:data:`MESH_SUFFIXES`) are looked for.

    A URDF given as text has the working directory for its folder. "Inside" is checked before
    anything is opened, with the URI's ``..`` collapsed (see :func:`_inside` for symbolic links).

    Raises:
        UrdfError: if the URI is not of a mesh file or leaves its folder (``package://../..``,
            ``../../etc/passwd``), or if no such file exists, naming the URI (and every place
            searched).
    """
    urdf_folder = Path(urdf_path).resolve().parent if urdf_path is not None else Path.cwd()
    if uri.startswith("package://"):
        package, _, rest = uri[len("package://") :].partition("/")
        if package in ("", ".", "..") or "\\" in package:
            raise UrdfError(f"mesh {shown(uri)} names no package folder", urdf_path, uri)
        roots = [Path(d) / package for d in package_dirs]
        if urdf_path is not None:
            for ancestor in Path(urdf_path).resolve().parents:
                if ancestor.name == package:
                    roots.append(ancestor)
                if ancestor.parent != ancestor:  # not /NAME: the system's folders are no package
                    roots.append(ancestor / package)
        candidates = [(root, root / rest) for root in roots]
        outside = f"package {shown(package)}"
    else:
        relative = Path(uri[len("file://") :] if uri.startswith("file://") else uri)
        candidates = [(urdf_folder, relative if relative.is_absolute() else urdf_folder / relative)]
        outside = f"the URDF's folder {urdf_folder}"
    for root, candidate in candidates:
        # refused before it is looked at: whether a file outside exists is no business of the URDF
        if not _inside(candidate, root):
            raise UrdfError(f"mesh {shown(uri)} points outside {outside}", urdf_path, uri)
    if Path(uri).suffix.lower() not in MESH_SUFFIXES:
        raise UrdfError(
            f"mesh {shown(uri)} is not a mesh file (nnac reads {', '.join(MESH_SUFFIXES)})",
            urdf_path, uri,
        )  # fmt: skip
    for _, candidate in candidates:
        if candidate.is_file():
            return candidate
    searched = [shown(candidate) for _, candidate in candidates]
    where = ", ".join(searched[:6]) + (" …" if len(searched) > 6 else "")
    raise UrdfError(f"mesh {shown(uri)} not found (looked in: {where})", urdf_path, uri)


def _inside(candidate: Path, root: Path) -> bool:
    """Whether ``candidate`` lies in ``root``, with ``..`` collapsed or with links followed.

    Either suffices: the URDF's text controls the ``..`` (collapsed without looking at the disk, it
    must stay in), not the links on disk; following links keeps a package reached through one (a
    ROS symlink install links each mesh to the source tree) and an absolute path through a linked
    folder inside.
    """
    lexical = Path(os.path.normpath(candidate)).is_relative_to(os.path.normpath(root))
    return lexical or candidate.resolve().is_relative_to(root.resolve())


def visual_meshes(
    description: UrdfDescription, package_dirs: tuple[Path, ...] = ()
) -> dict[str, list[Path]]:
    """The mesh files of each link's ``<visual>`` elements, resolved (see :func:`resolve_mesh_uri`).

    Returns:
        Link name → the resolved mesh files of its visuals (links without meshes are left out).

    Raises:
        UrdfError: for a mesh that cannot be found.
    """
    root = ET.fromstring(description.xml)
    meshes: dict[str, list[Path]] = {}
    for link in root.findall("link"):
        for mesh in link.findall("visual/geometry/mesh"):
            uri = mesh.get("filename", "")
            meshes.setdefault(link.get("name", ""), []).append(
                resolve_mesh_uri(uri, description.path, package_dirs)
            )
    return meshes


def absolute_mesh_paths(description: UrdfDescription, package_dirs: tuple[Path, ...] = ()) -> str:
    """The URDF text with every ``<mesh filename>`` replaced by its resolved absolute path.

    Raises:
        UrdfError: for a mesh that cannot be found.
    """
    root = ET.fromstring(description.xml)
    for mesh in root.iter("mesh"):
        mesh.set(
            "filename",
            str(resolve_mesh_uri(mesh.get("filename", ""), description.path, package_dirs)),
        )
    return ET.tostring(root, encoding="unicode")
