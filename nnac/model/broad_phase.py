"""The collision model's broad phase, compiled: the joint placements, the shapes' bounding spheres
placed with them, and the pairs whose spheres are closer than a distance (one pass, as it runs
every control step: the numpy it replaces cost about 25 µs on the Panda, and reading the joint
placements out of Pinocchio's data 8 µs against 1 µs for :func:`joint_placements`)."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def multiply4(left, right, out) -> None:
    """out = left @ right for 4 × 4 homogeneous transforms, written into ``out`` (which must not
    be either operand): the loops numba compiles without allocating."""
    for a in range(4):
        for b in range(4):
            value = 0.0
            for k in range(4):
                value += left[a, k] * right[k, b]
            out[a, b] = value


@njit(cache=True)
def joint_placements(
    q: np.ndarray,
    parents: np.ndarray,
    indices: np.ndarray,
    fixed: np.ndarray,
    linear: np.ndarray,
    angular: np.ndarray,
    out: np.ndarray,
) -> None:
    """Every joint's placement at q, world, into ``out`` (J, 4, 4) homogeneous: the parent's, the
    joint's fixed placement in it, then the joint's own motion exp(S q) for a revolute (S = (0, ω))
    or prismatic (S = (v, 0)) joint of one degree of freedom.

    Args:
        q: Joint positions [rad or m], (n,).  parents, indices: each joint's parent and velocity
            index, (J,) (joint 0, the world, is skipped).
        fixed: Each joint's placement in its parent's frame (J, 4, 4).
        linear, angular: Each joint's motion subspace in its own frame, v and ω, (J, 3) each.
    """
    out[0] = np.eye(4)
    motion = np.eye(4)
    local = np.empty((4, 4))
    for j in range(1, parents.size):
        angle = q[indices[j]]
        w0, w1, w2 = angular[j, 0], angular[j, 1], angular[j, 2]
        s, t = np.sin(angle), 1.0 - np.cos(angle)
        # Rodrigues' rotation about the unit ω (the identity for a prismatic joint, ω = 0)
        motion[0, 0], motion[0, 1], motion[0, 2] = (
            1 - t * (w1 * w1 + w2 * w2),
            t * w0 * w1 - s * w2,
            t * w0 * w2 + s * w1,
        )
        motion[1, 0], motion[1, 1], motion[1, 2] = (
            t * w0 * w1 + s * w2,
            1 - t * (w0 * w0 + w2 * w2),
            t * w1 * w2 - s * w0,
        )
        motion[2, 0], motion[2, 1], motion[2, 2] = (
            t * w0 * w2 - s * w1,
            t * w1 * w2 + s * w0,
            1 - t * (w0 * w0 + w1 * w1),
        )
        for i in range(3):
            motion[i, 3] = linear[j, i] * angle
        multiply4(out[parents[j]], fixed[j], local)
        multiply4(local, motion, out[j])


@njit(cache=True)
def segment_distance(p1, q1, p2, q2) -> float:
    """The least distance [m] between the segments p1–q1 and p2–q2, (3,) each (Ericson, Real-Time
    Collision Detection, 5.1.9)."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e, f = d1 @ d1, d2 @ d2, d2 @ r
    tiny = 1e-18
    if a <= tiny and e <= tiny:
        s = t = 0.0
    elif a <= tiny:
        s, t = 0.0, min(max(f / e, 0.0), 1.0)
    else:
        c = d1 @ r
        if e <= tiny:
            s, t = min(max(-c / a, 0.0), 1.0), 0.0
        else:
            b = d1 @ d2
            denominator = a * e - b * b
            s = min(max((b * f - c * e) / denominator, 0.0), 1.0) if denominator > tiny else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                s, t = min(max(-c / a, 0.0), 1.0), 0.0
            elif t > 1.0:
                s, t = min(max((b - c) / a, 0.0), 1.0), 1.0
    gap = p1 + s * d1 - p2 - t * d2
    return np.sqrt(gap @ gap)


@njit(cache=True)
def near_pairs(
    placements: np.ndarray,
    joints: np.ndarray,
    carried: np.ndarray,
    local: np.ndarray,
    centres: np.ndarray,
    first: np.ndarray,
    second: np.ndarray,
    reach: np.ndarray,
    segments: np.ndarray,
    placed: np.ndarray,
    radii: np.ndarray,
    pairs: np.ndarray,
    within: float,
    out: np.ndarray,
) -> int:
    """Place the carried shapes' bounding spheres and capsules and list the near pairs: those whose
    spheres' gap, then whose capsules' gap, is below ``within``.

    Args:
        placements: Every joint's placement, (J, 4, 4) homogeneous, world.
        joints: Every shape's parent joint, (S,).
        carried: The indices of the shapes a joint moves, (C,).
        local: Every shape's bounding-sphere centre in its parent joint's frame [m], (S, 3).
        centres: Every shape's world centre [m], (S, 3), updated in place for the carried ones
            (the others, fixed, are left as they are).
        first, second: Each pair's shapes, (P_all,).  reach: the sum of their spheres' radii [m].
        segments: Every shape's bounding-capsule segment in its parent joint's frame [m],
            (S, 2, 3), and ``placed`` the same in the world, updated like ``centres``.
        radii: The capsules' radii [m], (S,).
        pairs: The pairs to test (indices into the above), (P,).
        within: The distance [m] below which a pair's lower bound keeps it.
        out: Where the kept pairs are written, (≥ P,).

    Returns:
        How many pairs were kept (the first entries of ``out``); a bound (a gap between shapes
        that contain the pair's) never exceeds the pair's distance.
    """
    for c in range(carried.size):
        s = carried[c]
        j = joints[s]
        for i in range(3):
            value = placements[j, i, 3]
            start, end = value, value
            for k in range(3):
                value += placements[j, i, k] * local[s, k]
                start += placements[j, i, k] * segments[s, 0, k]
                end += placements[j, i, k] * segments[s, 1, k]
            centres[s, i], placed[s, 0, i], placed[s, 1, i] = value, start, end
    count = 0
    for p in range(pairs.size):
        pair = pairs[p]
        a, b = first[pair], second[pair]
        gap = 0.0
        for i in range(3):
            delta = centres[a, i] - centres[b, i]
            gap += delta * delta
        if np.sqrt(gap) - reach[pair] >= within:
            continue
        capsules = segment_distance(placed[a, 0], placed[a, 1], placed[b, 0], placed[b, 1])
        if capsules - radii[a] - radii[b] < within:
            out[count] = pair
            count += 1
    return count
