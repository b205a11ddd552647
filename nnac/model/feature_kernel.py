"""The features of a shape at its witness point, compiled (:mod:`nnac.model.distance_derivatives`
states what they are for): which vertex, edge or face of a box or a convex shape, which part of a
capsule, the witness point lies on. Loops only, no BLAS."""

from __future__ import annotations

import numpy as np
from numba import njit

#: Shape codes, and feature kinds: a point (a vertex, a sphere, a capsule's end), a line (an edge,
#: a capsule's side), a plane (a face).
SPHERE, CAPSULE, BOX, CONVEX = 0, 1, 2, 3
POINT, LINE, PLANE = 0, 1, 2


@njit(cache=True)
def cross3(a0, a1, a2, b0, b1, b2):
    """a × b for a = (a0, a1, a2), b = (b0, b1, b2), as three numbers."""
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(cache=True)
def convex_rank(
    vertices: np.ndarray, outward: np.ndarray, tolerance: float, direction: np.ndarray
) -> int:
    """The feature of a convex shape that is extreme along ``outward`` (its own frame, (3,)): 0 a
    vertex, 1 an edge (its direction, unnormalised, written to ``direction`` (3,)), 2 a face.

    Args:
        vertices: The shape's vertices in its frame [m], (V, 3).
        tolerance: Support values within this much [m] of the largest belong to the feature.
    """
    count = vertices.shape[0]
    support = np.empty(count)
    best = -np.inf
    for v in range(count):
        value = vertices[v, 0] * outward[0] + vertices[v, 1] * outward[1]
        value += vertices[v, 2] * outward[2]
        support[v] = value
        best = max(best, value)
    first = -1
    far, far_distance = -1, 0.0
    for v in range(count):  # the touching vertex farthest from the first one
        if support[v] >= best - tolerance:
            if first < 0:
                first = v
                continue
            distance = 0.0
            for i in range(3):
                distance += (vertices[v, i] - vertices[first, i]) ** 2
            if distance > far_distance:
                far, far_distance = v, distance
    if far < 0 or np.sqrt(far_distance) <= tolerance:
        return 0
    for i in range(3):
        direction[i] = vertices[far, i] - vertices[first, i]
    length = np.sqrt(far_distance)
    for v in range(count):  # any touching vertex off that line makes a face
        if support[v] >= best - tolerance:
            d0 = vertices[v, 0] - vertices[first, 0]
            d1 = vertices[v, 1] - vertices[first, 1]
            d2 = vertices[v, 2] - vertices[first, 2]
            x0, x1, x2 = cross3(d0, d1, d2, direction[0], direction[1], direction[2])
            if np.sqrt(x0 * x0 + x1 * x1 + x2 * x2) / length > tolerance:
                return 2
    return 1


@njit(cache=True)
def side_feature(
    code: int,
    parameters: np.ndarray,
    rotation: np.ndarray,
    centre: np.ndarray,
    point: np.ndarray,
    outward: np.ndarray,
    vertices: np.ndarray,
    tolerance: float,
    core: np.ndarray,
    direction: np.ndarray,
):
    """One shape's feature at its witness point (:mod:`nnac.model.distance_derivatives`): writes
    its core [m] to ``core`` (3,) and a line's direction to ``direction`` (3,), world; returns its
    radius [m] and kind (:data:`POINT`, :data:`LINE`, :data:`PLANE`).

    Args:
        code: :data:`SPHERE` (``parameters``: radius), :data:`CAPSULE` (radius, half length, along
            its local z), :data:`BOX` (half sides) or :data:`CONVEX` (``vertices`` (V, 3), its own
            frame).
        rotation, centre: The shape's placement, world, (3, 3) and (3,) [m].
        point: Its witness point [m], (3,).  outward: unit, from it toward the other shape, (3,).
        tolerance: How near [m] to a face or a support value counts as on it.
    """
    for i in range(3):
        core[i] = point[i]
        direction[i] = 0.0
    if code == SPHERE:
        for i in range(3):
            core[i] = centre[i]
        return parameters[0], POINT
    if code == CAPSULE:
        radius, half = parameters[0], parameters[1]
        t = 0.0
        for i in range(3):
            t += (point[i] - radius * outward[i] - centre[i]) * rotation[i, 2]
        clipped = min(max(t, -half), half)
        for i in range(3):
            core[i] = centre[i] + clipped * rotation[i, 2]
            direction[i] = rotation[i, 2]
        return radius, (LINE if abs(t) < half - tolerance else POINT)
    local = np.zeros(3)  # the direction (or point) in the shape's frame
    if code == BOX:
        faces, free = 0, 0
        for k in range(3):
            value = 0.0
            for i in range(3):
                value += rotation[i, k] * (point[i] - centre[i])
            if abs(value) >= parameters[k] - tolerance:
                faces += 1
            else:
                free = k
        if faces == 1:
            return 0.0, PLANE
        if faces == 2:  # on an edge, along the free axis
            for i in range(3):
                direction[i] = rotation[i, free]
            return 0.0, LINE
        return 0.0, POINT  # a vertex (or inside)
    for k in range(3):
        for i in range(3):
            local[k] += rotation[i, k] * outward[i]
    edge = np.zeros(3)
    rank = convex_rank(vertices, local, tolerance, edge)
    if rank == LINE:
        for i in range(3):
            for k in range(3):
                direction[i] += rotation[i, k] * edge[k]
    return 0.0, rank
