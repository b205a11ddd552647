"""The gradient and Hessian of a pair's distance d(q), from its witness points and the features
they lie on.

**Gradient** (exact wherever the witness points are unique): ∇d = (J₂ − J₁)ᵀ n, J_i the Jacobian
of shape i's body point at its witness point (zero for an obstacle), n the unit normal from the
first shape toward the second (envelope theorem: the witness points slide on the surfaces, which
changes d only at second order).

**Hessian.** Near its witness point each shape is described by the feature the point lies on
(:func:`feature`): a *core* — a body point c_i (the witness point itself on a polytope, the centre
of a sphere, the nearest point of a capsule's segment) — a radius r_i (a sphere's or a capsule's,
else 0) and the *flat* directions E_i along which the feature extends (none for a vertex, a sphere
or a capsule's end; the edge or the capsule's axis; a face's plane). Locally the distance is then
that between two flats that move with their bodies:

    d(q) = min_t |w(q, t)| − r₁ − r₂,   w = c₂ + E₂ t₂ − c₁ − E₁ t₁,

and its Hessian, by the implicit-function theorem at t = 0, is (E = [−E₁, E₂] ⊥ n, A = EᵀE,
ρ = |c₂ − c₁| = d + r₁ + r₂, J = J_c₂ − J_c₁, G_ja = n·(ω_j × E_a) for the joints j that move
column a's body, W_jk = ∂²(c₂ − c₁)/∂q_j∂q_k):

    ∇²d = Jᵀ (I − nnᵀ − E A⁺ Eᵀ) J / ρ − (Jᵀ E A⁺ Gᵀ + G A⁺ Eᵀ J) − ρ G A⁺ Gᵀ + n·W.

It is **exact** for every pair of such features: vertex, edge and face of a box or of a hull,
spheres, capsules (their sides and their ends), obstacles included — e.g. vertex–face, where the
1/ρ term vanishes (I − nnᵀ − E A⁺ Eᵀ = 0), or sphere–sphere, where it is (I − nnᵀ)/ρ. Where the
nearest features change (a witness point crossing from a face onto an edge) the Hessian jumps, as
the distance of two polytopes is only once continuously differentiable there. Two parallel
features (an edge along a face, two parallel edges) have no unique witness points: A⁺ then picks
the least-norm motion, and the Hessian is that of one of the feature pairs they touch with. Where
the shapes overlap (d ≤ 0) the formula is not exact (coal's witness points are then EPA's). A
caller may floor the ρ that the 1/ρ term divides by (``floor``): the Hessian is then exact where
ρ is at least the floor, and that term's curvature is capped elsewhere.

The features are read from the shapes (:func:`nnac.model.feature_kernel.side_feature`): a box's
from which of its faces the witness point lies on, a convex shape's (a mesh's hull) from the
vertices whose support along the normal is within :data:`FEATURE_TOLERANCE` of the largest (one:
a vertex; on a line: an edge; else a face), a capsule's from where its core falls on the segment.
The arithmetic is compiled (:mod:`nnac.model.distance_kernel`): it runs for every pair within the
safety distance at every control step.
"""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin

from nnac.model.arm_state import ArmState
from nnac.model.distance_kernel import contact_terms
from nnac.model.feature_kernel import BOX, CAPSULE, CONVEX, SPHERE

#: Support values and face tests within this share of a shape's bounding radius count as one
#: feature [-].
FEATURE_TOLERANCE = 1e-6
#: The least ρ [m] the Hessian divides by unless told otherwise.
RHO_FLOOR = 1e-9
_NO_VERTICES = np.zeros((0, 3))


def shape_table(shapes) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Each coal shape's code (S,), parameters (S, 3) [m], and the convex shapes' vertices in their
    own frames stacked (V, 3) with each shape's first row (S + 1,), as the compiled features read
    them.

    Raises:
        TypeError: for a shape that is not a sphere, capsule, box or convex shape
            (:func:`nnac.model.collision_geometry.measurable` never gives one).
    """
    codes, parameters, vertices = [], [], [np.zeros((0, 3))]
    for shape in shapes:
        if isinstance(shape, coal.Sphere):
            codes.append(SPHERE)
            parameters.append([shape.radius, 0.0, 0.0])
        elif isinstance(shape, coal.Capsule):
            codes.append(CAPSULE)
            parameters.append([shape.radius, shape.halfLength, 0.0])
        elif isinstance(shape, coal.Box):
            codes.append(BOX)
            parameters.append(list(shape.halfSide))
        elif isinstance(shape, coal.ConvexBase):
            codes.append(CONVEX)
            parameters.append([0.0, 0.0, 0.0])
        else:
            raise TypeError(f"no feature for a {type(shape).__name__}")
        convex = isinstance(shape, coal.ConvexBase)
        vertices.append(np.asarray(shape.points(), dtype=float) if convex else np.zeros((0, 3)))
    offsets = np.cumsum([0] + [len(v) for v in vertices[1:]]).astype(np.int64)
    table = np.array(parameters, dtype=float).reshape(-1, 3)
    return np.array(codes, dtype=np.int64), table, np.vstack(vertices), offsets


class Contacts:
    """Preallocated rows for the contacts of one query (:func:`gather`): each contact's pair,
    signed distance [m], witness points [m] (P, 2, 3) and normal (P, 3), world; ``count`` rows used.
    """

    def __init__(self, size: int):
        self.pairs = np.zeros(size, dtype=np.int64)
        self.distances = np.zeros(size)
        self.points = np.zeros((size, 2, 3))
        self.normals = np.zeros((size, 3))
        self.count = 0


def gather(model, collision, pairs, within: float, contacts: Contacts) -> int:
    """coal's distance for each of ``pairs`` (the shapes placed in ``collision``), the ones below
    ``within`` [m] written to ``contacts``; returns how many."""
    count = 0
    geometry, data = model.geometry, collision.geometry
    for pair in pairs:
        result = pin.computeDistance(geometry, data, int(pair))
        distance = result.min_distance
        if distance < within:
            contacts.pairs[count], contacts.distances[count] = pair, distance
            contacts.points[count, 0] = result.getNearestPoint1()
            contacts.points[count, 1] = result.getNearestPoint2()
            contacts.normals[count] = result.normal
            count += 1
    contacts.count = count
    return count


def add_contacts(arm: ArmState, model, collision, contacts: Contacts, gradient: np.ndarray,
                 hessian: np.ndarray, floor: float = RHO_FLOOR,
                 barrier: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0),
                 plane: bool = False) -> float:  # fmt: skip
    """Σ φ(d) over the gathered contacts, adding Σ φ'(d)∇d to ``gradient`` (n,) and
    Σ φ''(d)∇d∇dᵀ + φ'(d)∇²d to ``hessian`` (n, n), φ the barrier of
    :mod:`nnac.tasks.criteria.distance_barrier` given as ``barrier`` = (s [m], a [m], C [1/m²],
    b [m], C_in [1/m²]) (:func:`~nnac.model.distance_kernel.barrier`); with C = 0, the raw Σ d,
    Σ ∇d and Σ ∇²d (see the module docstring for ∇d and ∇²d).

    Args:
        model, collision: The :class:`~nnac.model.collision.CollisionModel` and its data, its
            joint placements (``collision.placements``) at the arm's state.
        floor: The least ρ [m] the 1/ρ term divides by.
        plane: Add the witness plane's ∇²d, n·W (:func:`nnac.model.distance_kernel.contact_terms`),
            instead of the exact one: continuous where the nearest features change.
    """
    linear = np.array(arm.data.J[:3], dtype=float).reshape(3, arm.n)
    return contact_terms(contacts.count, contacts.pairs, contacts.distances, contacts.points,
                         contacts.normals, model.pair_first, model.pair_second,
                         collision.placements, model.shape_placements, model.codes,
                         model.parameters, model.tolerances, model.vertices, model.vertex_offsets,
                         model.joints, model.moved, arm.joint_axes(), linear, arm.ancestry, floor,
                         *barrier, plane, gradient, hessian)  # fmt: skip


def pair_derivatives(arm: ArmState, model, collision, pair: int, floor: float = RHO_FLOOR,
                     plane: bool = False):  # fmt: skip
    """d [m], ∇d (n,) [m/rad] and ∇²d (n, n) [m/rad²] of one pair of a
    :class:`~nnac.model.collision.CollisionModel` at the arm's state (its shapes placed in
    ``collision`` from ``arm.data``: :meth:`~nnac.model.collision.CollisionModel.place`); with
    ``plane``, the witness plane's ∇²d instead (:func:`add_contacts`)."""
    contacts = Contacts(1)
    gather(model, collision, [pair], np.inf, contacts)
    gradient, hessian = np.zeros(arm.n), np.zeros((arm.n, arm.n))
    distance = add_contacts(arm, model, collision, contacts, gradient, hessian, floor,
                            plane=plane)  # fmt: skip
    return float(distance), gradient, hessian
