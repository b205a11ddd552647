"""Meshes made small enough to embed in a page: vertex clustering on a grid.

A visual mesh of a real arm is far finer than a page needs (the Panda's eleven COLLADA files hold
69 731 vertices in 10.5 MB of text). :func:`compact_mesh` snaps every vertex to a cubic grid of side
``cell``, merges the vertices that fall in one cell into their mean, and drops the triangles that
collapse; what is left is the same surface to within about one cell, as float32 vertices and
uint32 faces (the arrays meshcat packs as typed arrays). The arm's reach sets the cell
(:data:`CELL_SHARE`), so that a large arm and a small one lose the same share of their detail.
"""

from __future__ import annotations

import numpy as np

#: The grid's cell as a share of the arm's reach: 1/200, 5.4 mm on the Panda's 1.09 m (0.5 % of the
#: picture's width when the arm fills it).
CELL_SHARE = 1.0 / 200.0


def bvh_arrays(geometry) -> tuple[np.ndarray, np.ndarray]:
    """The vertices (V, 3) [m] and triangles (T, 3) of a coal ``BVHModelBase`` (a URDF mesh as
    Pinocchio loaded it, its scale already applied)."""
    vertices = np.asarray(geometry.vertices(), dtype=float).reshape(-1, 3)
    faces = np.empty((geometry.num_tris, 3), dtype=np.int64)
    for k in range(geometry.num_tris):
        triangle = geometry.tri_indices(k)
        faces[k] = (triangle[0], triangle[1], triangle[2])
    return vertices, faces


def compact_mesh(
    vertices: np.ndarray, faces: np.ndarray, cell: float
) -> tuple[np.ndarray, np.ndarray]:
    """The mesh (vertices (V, 3) [m], faces (T, 3) of indices) clustered on a grid of side
    ``cell`` [m]: float32 vertices (V', 3) and uint32 faces (T', 3), V' ≤ V, T' ≤ T.

    Each triangle keeps its winding (so its outward normal); a triangle whose corners share a cell
    is dropped, and so is a second copy of one already kept. A mesh with nothing left (smaller
    than a cell) comes back as it was, so that no part of the arm disappears.
    """
    vertices = np.asarray(vertices, dtype=float).reshape(-1, 3)
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    if not (cell > 0) or not len(faces):
        return vertices.astype(np.float32), faces.astype(np.uint32)
    keys = np.floor(vertices / cell).astype(np.int64)
    _, cluster, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    cluster = cluster.reshape(-1)
    merged = np.zeros((counts.size, 3))
    np.add.at(merged, cluster, vertices)
    merged /= counts[:, None]
    snapped = cluster[faces]
    whole = (
        (snapped[:, 0] != snapped[:, 1])
        & (snapped[:, 1] != snapped[:, 2])
        & (snapped[:, 0] != snapped[:, 2])
    )
    snapped = snapped[whole]
    if not len(snapped):
        return vertices.astype(np.float32), faces.astype(np.uint32)
    _, first = np.unique(np.sort(snapped, axis=1), axis=0, return_index=True)
    snapped = snapped[np.sort(first)]
    used, renumbered = np.unique(snapped, return_inverse=True)  # clusters no triangle uses go
    return merged[used].astype(np.float32), renumbered.reshape(-1, 3).astype(np.uint32)
