"""The distance derivatives' arithmetic, compiled (:mod:`nnac.model.distance_derivatives` states
the formulas): it runs for every pair within the safety distance at every control step, and the
numpy it replaces cost about half a millisecond a pair (numpy's cross products alone 15 µs each).
Loops only, no BLAS: every size here is 3 or the arm's n."""

from __future__ import annotations

import numpy as np
from numba import njit

from nnac.model.broad_phase import multiply4
from nnac.model.feature_kernel import cross3, side_feature

#: Two flat directions are one where the second's part orthogonal to the first is below this [-].
INDEPENDENT = 1e-6


@njit(cache=True)
def _flats(normal, kind_first, kind_second, direction_first, direction_second):
    """The candidate flat directions (3, 4) (unit, orthogonal to n) and their sides (k,)."""
    flats = np.zeros((3, 4))
    sides = np.zeros(4, dtype=np.int64)
    count = 0
    for side in range(1, 3):
        kind = kind_first if side == 1 else kind_second
        direction = direction_first if side == 1 else direction_second
        if kind == 0:
            continue
        if kind == 2:  # n × e for the axis e least along n, then n × (n × e)
            a = np.argmin(np.abs(normal))
            helper = np.zeros(3)
            helper[a] = 1.0
            u = _unit(*cross3(normal[0], normal[1], normal[2], helper[0], helper[1], helper[2]))
            v = _unit(*cross3(normal[0], normal[1], normal[2], u[0], u[1], u[2]))
            for i in range(3):
                flats[i, count], flats[i, count + 1] = u[i], v[i]
            sides[count] = sides[count + 1] = side
            count += 2
        else:
            along = direction[0] * normal[0] + direction[1] * normal[1] + direction[2] * normal[2]
            u = _unit(direction[0] - along * normal[0], direction[1] - along * normal[1],
                      direction[2] - along * normal[2])  # fmt: skip
            for i in range(3):
                flats[i, count] = u[i]
            sides[count] = side
            count += 1
    return flats, sides[:count]


@njit(cache=True)
def _unit(x, y, z):
    norm = np.sqrt(x * x + y * y + z * z)
    out = np.empty(3)
    out[0], out[1], out[2] = x / norm, y / norm, z / norm
    return out


@njit(cache=True)
def distance_terms(
    axes: np.ndarray,
    linear: np.ndarray,
    ancestry: np.ndarray,
    moved_first: np.ndarray,
    moved_second: np.ndarray,
    core_first: np.ndarray,
    core_second: np.ndarray,
    normal: np.ndarray,
    kind_first: int,
    kind_second: int,
    direction_first: np.ndarray,
    direction_second: np.ndarray,
    rho_floor: float,
    gradient: np.ndarray,
    hessian: np.ndarray,
) -> None:
    """∇d (n,) and ∇²d (n, n) of one pair's distance, written to ``gradient`` and ``hessian``.

    Args:
        axes: The joint axes ω, world, (3, n) (zero columns for prismatic joints).
        linear: The joint Jacobians' linear rows, world (velocity of the point at the origin), (3, n).
        ancestry: A[j, k] true where joint j strictly precedes joint k, (n, n).
        moved_first, moved_second: The joints that move each side's body, (n,) (all false for the
            world).
        core_first, core_second: The sides' cores [m], world, (3,).
        normal: Unit normal from the first side toward the second, (3,).
        kind_first, kind_second: Each side's feature: 0 a point, 1 a line, 2 a plane.
        direction_first, direction_second: A line's direction, world, (3,) (read for lines only).
        rho_floor: The least ρ [m] the curvature term Jᵀ(I − nnᵀ − EA⁻¹Eᵀ)J / ρ divides by.

    The flat directions are the lines' directions made orthogonal to n and the planes' two axes
    orthogonal to n, the first side's first; one that depends on those before it (parallel
    features: an edge along a face) is left out, and at most two are kept (they lie in the plane
    orthogonal to n).
    """
    n = axes.shape[1]
    jac = np.zeros((3, n))  # J = J_c2 − J_c1
    crossed = np.zeros((3, n))  # column j: n × ω_j
    for k in range(n):
        w0, w1, w2 = axes[0, k], axes[1, k], axes[2, k]
        if moved_second[k]:
            v0, v1, v2 = cross3(w0, w1, w2, core_second[0], core_second[1], core_second[2])
            jac[0, k] += linear[0, k] + v0
            jac[1, k] += linear[1, k] + v1
            jac[2, k] += linear[2, k] + v2
        if moved_first[k]:
            v0, v1, v2 = cross3(w0, w1, w2, core_first[0], core_first[1], core_first[2])
            jac[0, k] -= linear[0, k] + v0
            jac[1, k] -= linear[1, k] + v1
            jac[2, k] -= linear[2, k] + v2
        c0, c1, c2 = cross3(normal[0], normal[1], normal[2], w0, w1, w2)
        crossed[0, k], crossed[1, k], crossed[2, k] = c0, c1, c2
    for k in range(n):
        gradient[k] = jac[0, k] * normal[0] + jac[1, k] * normal[1] + jac[2, k] * normal[2]
    rho = 0.0
    for i in range(3):
        rho += (core_second[i] - core_first[i]) ** 2
    rho = np.sqrt(rho)
    divisor = max(rho, rho_floor)
    flats, flat_sides = _flats(normal, kind_first, kind_second, direction_first, direction_second)
    # the flats kept: independent, at most two (they lie in the plane orthogonal to n)
    kept = np.zeros((3, 2))
    kept_side = np.zeros(2, dtype=np.int64)
    count = 0
    for a in range(flat_sides.size):
        if count == 2:
            break
        r0, r1, r2 = flats[0, a], flats[1, a], flats[2, a]
        if count == 1:
            along = r0 * kept[0, 0] + r1 * kept[1, 0] + r2 * kept[2, 0]
            e0, e1, e2 = r0 - along * kept[0, 0], r1 - along * kept[1, 0], r2 - along * kept[2, 0]
            if np.sqrt(e0 * e0 + e1 * e1 + e2 * e2) < INDEPENDENT:
                continue
        sign = -1.0 if flat_sides[a] == 1 else 1.0  # E = [−E₁, E₂]
        kept[0, count], kept[1, count], kept[2, count] = sign * r0, sign * r1, sign * r2
        kept_side[count] = flat_sides[a]
        count += 1
    # A⁻¹ of A = EᵀE (k ≤ 2, explicit)
    inverse = np.zeros((2, 2))
    if count == 1:
        inverse[0, 0] = 1.0 / (kept[0, 0] ** 2 + kept[1, 0] ** 2 + kept[2, 0] ** 2)
    elif count == 2:
        a00 = kept[0, 0] ** 2 + kept[1, 0] ** 2 + kept[2, 0] ** 2
        a11 = kept[0, 1] ** 2 + kept[1, 1] ** 2 + kept[2, 1] ** 2
        a01 = kept[0, 0] * kept[0, 1] + kept[1, 0] * kept[1, 1] + kept[2, 0] * kept[2, 1]
        det = a00 * a11 - a01 * a01
        inverse[0, 0], inverse[1, 1] = a11 / det, a00 / det
        inverse[0, 1] = inverse[1, 0] = -a01 / det
    # JᵀE (n, k) and G (n, k): G_ja = (n × ω_j)·E_a for the joints that move column a's body
    along = np.zeros((n, 2))
    twist = np.zeros((n, 2))
    for j in range(n):
        for a in range(count):
            along[j, a] = jac[0, j] * kept[0, a] + jac[1, j] * kept[1, a] + jac[2, j] * kept[2, a]
            moved = moved_first[j] if kept_side[a] == 1 else moved_second[j]
            if moved:
                twist[j, a] = (crossed[0, j] * kept[0, a] + crossed[1, j] * kept[1, a]
                               + crossed[2, j] * kept[2, a])  # fmt: skip
    for j in range(n):
        nj = jac[0, j] * normal[0] + jac[1, j] * normal[1] + jac[2, j] * normal[2]
        for k in range(j, n):
            nk = jac[0, k] * normal[0] + jac[1, k] * normal[1] + jac[2, k] * normal[2]
            # Jᵀ(I − nnᵀ)J / ρ
            value = (jac[0, j] * jac[0, k] + jac[1, j] * jac[1, k] + jac[2, j] * jac[2, k]
                     - nj * nk) / divisor  # fmt: skip
            # n·W: n·∂J_k/∂q_j = (n × ω_j)·J_k where j precedes k, else (n × ω_k)·J_j
            if ancestry[j, k]:
                value += crossed[0, j] * jac[0, k] + crossed[1, j] * jac[1, k]
                value += crossed[2, j] * jac[2, k]
            else:
                value += crossed[0, k] * jac[0, j] + crossed[1, k] * jac[1, j]
                value += crossed[2, k] * jac[2, j]
            for a in range(count):
                for b in range(count):
                    weight = inverse[a, b]
                    value -= along[j, a] * weight * along[k, b] / divisor
                    value -= along[j, a] * weight * twist[k, b] + twist[j, a] * weight * along[k, b]
                    value -= rho * twist[j, a] * weight * twist[k, b]
            hessian[j, k] = value
            hessian[k, j] = value


@njit(cache=True)
def barrier(distance: float, safety: float, ramp: float, outer: float, rise: float,
            inner: float):  # fmt: skip
    """φ(d), φ'(d) and φ''(d) of the distance barrier (:mod:`nnac.tasks.criteria.distance_barrier`):
    with z = max(0, s − d), φ'' = C z / a up to z = a (the ramp, C = ``outer``), then from C up
    to C_in = ``inner`` linearly over the next ``rise`` b, then C_in, on past contact."""
    z = max(safety - distance, 0.0)
    if z <= ramp:
        return outer * z**3 / (6.0 * ramp), -0.5 * outer * z * z / ramp, outer * z / ramp
    # φ, its slope along z and φ'' are continuous at each joint of the pieces
    value, slope = outer * ramp * ramp / 6.0, 0.5 * outer * ramp
    climb = (inner - outer) / rise  # dφ''/dz over the rise [1/m³]
    u = z - ramp
    if u <= rise:
        return (value + slope * u + 0.5 * outer * u * u + climb * u**3 / 6.0,
                -(slope + outer * u + 0.5 * climb * u * u), outer + climb * u)  # fmt: skip
    value += slope * rise + 0.5 * outer * rise * rise + climb * rise**3 / 6.0
    slope += outer * rise + 0.5 * climb * rise * rise
    v = u - rise
    return value + slope * v + 0.5 * inner * v * v, -(slope + inner * v), inner


@njit(cache=True)
def contact_terms(
    count: int,
    pairs: np.ndarray,
    distances: np.ndarray,
    points: np.ndarray,
    normals: np.ndarray,
    first: np.ndarray,
    second: np.ndarray,
    joint_placements: np.ndarray,
    shape_placements: np.ndarray,
    codes: np.ndarray,
    parameters: np.ndarray,
    tolerances: np.ndarray,
    vertices: np.ndarray,
    offsets: np.ndarray,
    joints: np.ndarray,
    moved: np.ndarray,
    axes: np.ndarray,
    linear: np.ndarray,
    ancestry: np.ndarray,
    rho_floor: float,
    safety: float,
    ramp: float,
    outer: float,
    rise: float,
    inner: float,
    plane: bool,
    gradient: np.ndarray,
    hessian: np.ndarray,
) -> float:
    """Σ φ(d) over ``count`` contacts, adding Σ φ'(d) ∇d to ``gradient`` (n,) and
    Σ φ''(d) ∇d∇dᵀ + φ'(d) ∇²d to ``hessian`` (n, n); with ``outer`` = 0 the raw sums, Σ d,
    Σ ∇d and Σ ∇²d, instead.

    Args:
        count: How many contacts (the first rows of the next four).
        pairs: Each contact's pair (P,).  distances: coal's signed distance [m] (P,).
        points: The witness points on the first and second shape [m], world, (P, 2, 3).
        normals: coal's normal, from the first shape toward the second, (P, 3).
        first, second: Every pair's shapes (all pairs).
        joint_placements: Every joint's placement, world, (J, 4, 4).
        shape_placements: Every shape's placement in its parent joint's frame, (S, 4, 4).
        codes, parameters, tolerances: Every shape's code (S,), parameters (S, 3) and feature
            tolerance (S,) [m].
        vertices, offsets: Every convex shape's vertices in its frame, stacked (V, 3), shape s's
            rows ``offsets[s]:offsets[s + 1]``.
        joints: Every shape's parent joint (S,).  moved: per joint, the joints that move its
            body (J, n).
        axes, linear, ancestry: The state's joint axes (3, n), its joint Jacobians' linear rows
            (3, n) and the strict ancestry (n, n) (:func:`distance_terms`).
        rho_floor: The least ρ [m] the 1/ρ term divides by.  safety, ramp, outer, rise, inner:
            the barrier's s [m], its ramp a [m], its curvature C [1/m²] at the ramp's end, the
            rise b [m] over which the curvature climbs to ``inner`` C_in [1/m²] (:func:`barrier`).
        plane: Whether ∇²d is the witness plane's, n·W at the witness points (the Hessian of
            n·(p₂ − p₁) with n fixed in the world and both witness points on their bodies), instead of
            the exact one of the nearest features: it leaves out the curvature across the normal
            and the features' turning, which jump where the nearest features change.
    """
    n = axes.shape[1]
    core_first, core_second = np.empty(3), np.empty(3)
    direction_first, direction_second = np.empty(3), np.empty(3)
    placed = np.empty((2, 4, 4))
    g, h = np.empty(n), np.empty((n, n))
    total = 0.0
    for c in range(count):
        pair = pairs[c]
        shapes = (first[pair], second[pair])
        normal = normals[c]
        a, b = shapes
        if plane:  # two body points, no flats, no 1/ρ term: n·W at the witness points
            distance_terms(axes, linear, ancestry, moved[joints[a]], moved[joints[b]],
                           points[c, 0], points[c, 1], normal, 0, 0, direction_first,
                           direction_second, np.inf, g, h)  # fmt: skip
        else:
            for side in range(2):  # the shapes placed, for their features
                shape = shapes[side]
                multiply4(joint_placements[joints[shape]], shape_placements[shape], placed[side])
            _, kind_first = side_feature(
                codes[a], parameters[a], placed[0, :3, :3], placed[0, :3, 3], points[c, 0],
                normal, vertices[offsets[a] : offsets[a + 1]], tolerances[a], core_first,
                direction_first,
            )  # fmt: skip
            _, kind_second = side_feature(
                codes[b], parameters[b], placed[1, :3, :3], placed[1, :3, 3], points[c, 1],
                -normal, vertices[offsets[b] : offsets[b + 1]], tolerances[b], core_second,
                direction_second,
            )  # fmt: skip
            distance_terms(axes, linear, ancestry, moved[joints[a]], moved[joints[b]],
                           core_first, core_second, normal, kind_first, kind_second,
                           direction_first, direction_second, rho_floor, g, h)  # fmt: skip
        if outer == 0.0:
            value, slope, curvature = distances[c], 1.0, 0.0
        else:
            value, slope, curvature = barrier(distances[c], safety, ramp, outer, rise, inner)
        total += value
        for j in range(n):
            gradient[j] += slope * g[j]
            for k in range(n):
                hessian[j, k] += curvature * g[j] * g[k] + slope * h[j, k]
    return total
