"""The collision model's broad phase, compiled: the shapes' bounding spheres placed with the joint
placements, and the pairs whose spheres are closer than a distance (one pass, as it runs every
control step; the numpy it replaces cost about 25 µs on the Panda)."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def near_pairs(
    placements: np.ndarray,
    slot: np.ndarray,
    carried: np.ndarray,
    local: np.ndarray,
    centres: np.ndarray,
    first: np.ndarray,
    second: np.ndarray,
    reach: np.ndarray,
    pairs: np.ndarray,
    within: float,
    out: np.ndarray,
) -> int:
    """Place the carried shapes' bounding spheres and list the near pairs.

    Args:
        placements: The moving joints' placements, (J, 4, 4) homogeneous, world.
        slot: For each carried shape, its joint's row in ``placements``, (C,).
        carried: The carried shapes' indices, (C,).
        local: Every shape's bounding-sphere centre in its parent joint's frame [m], (S, 3).
        centres: Every shape's world centre [m], (S, 3), updated in place for the carried ones
            (the others, fixed, are left as they are).
        first, second: Each pair's shapes, (P_all,).  reach: the sum of their radii [m], (P_all,).
        pairs: The pairs to test (indices into the above), (P,).
        within: The distance [m] below which a pair's lower bound keeps it.
        out: Where the kept pairs are written, (≥ P,).

    Returns:
        How many pairs were kept (the first entries of ``out``); a bound (the spheres' gap) never
        exceeds the pair's distance.
    """
    for c in range(carried.size):
        s, j = carried[c], slot[c]
        for i in range(3):
            value = placements[j, i, 3]
            for k in range(3):
                value += placements[j, i, k] * local[s, k]
            centres[s, i] = value
    count = 0
    for p in range(pairs.size):
        pair = pairs[p]
        a, b = first[pair], second[pair]
        gap = 0.0
        for i in range(3):
            delta = centres[a, i] - centres[b, i]
            gap += delta * delta
        if np.sqrt(gap) - reach[pair] < within:
            out[count] = pair
            count += 1
    return count
