"""Where a URDF's meshes are: ``package://``, ``file://`` and relative URIs resolved to files."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from nnac.exceptions import UrdfError
from nnac.urdf import UrdfDescription


def resolve_mesh_uri(uri: str, urdf_path: Path | None, package_dirs: tuple[Path, ...] = ()) -> Path:
    """The file a URDF ``<mesh filename>`` points at.

    * ``package://NAME/rest``: ``DIR/NAME/rest`` for each of ``package_dirs``, then the URDF file's
      ancestors: an ancestor folder called NAME (a ROS package), or ``ANCESTOR/NAME/rest``.
    * ``file:///abs/path``: that path.
    * a relative path: relative to the URDF file's folder.

    Raises:
        UrdfError: if no such file exists, naming the URI and every place searched.
    """
    searched: list[Path] = []
    if uri.startswith("package://"):
        package, _, rest = uri[len("package://") :].partition("/")
        candidates = [Path(d) / package / rest for d in package_dirs]
        if urdf_path is not None:
            for ancestor in Path(urdf_path).resolve().parents:
                if ancestor.name == package:
                    candidates.append(ancestor / rest)
                candidates.append(ancestor / package / rest)
    elif uri.startswith("file://"):
        candidates = [Path(uri[len("file://") :])]
    else:
        base = Path(urdf_path).resolve().parent if urdf_path is not None else Path.cwd()
        candidates = [Path(uri) if Path(uri).is_absolute() else base / uri]
    for candidate in candidates:
        searched.append(candidate)
        if candidate.is_file():
            return candidate
    where = ", ".join(str(p) for p in searched[:6]) + (" …" if len(searched) > 6 else "")
    raise UrdfError(f"mesh {uri!r} not found (looked in: {where})", urdf_path, uri)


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
