"""The barrier on distances that ``clearance`` and ``self_collision`` share (one class, their base).

Ω = Σ_pairs φ(d), d a pair's signed distance [m] (:mod:`nnac.model.collision`), with z = max(0, s − d),
s the safety distance [m], a = :data:`RAMP`·s, b = :data:`RISE`·s, C = κ / L² [1/m²] (κ =
:data:`STIFFNESS`, L the arm's reach [m], :func:`nnac.model.reach.reach`) and C_in = :data:`INNER`·C:

    φ''(d) = C z / a                     for z ≤ a          (from 0 at d = s to C at d = s/2),
    φ''(d) = C + (C_in − C)(z − a) / b   for a < z ≤ a + b  (on to C_in at d = 0.3·s),
    φ''(d) = C_in                        for z > a + b      (on to contact and past it),

φ' and φ its integrals, zero at d = s (:func:`nnac.model.distance_kernel.barrier`). φ is zero from
s on and twice continuously differentiable everywhere (φ = φ' = φ'' = 0 at d = s), so J_h stays
continuous as a pair enters the zone or goes deeper. Its curvature is bounded, φ'' ≤ C_in
everywhere, inside an obstacle too: along its own direction the barrier's curvature in joint
space, φ''(∇d·u)² for a unit joint motion u, is at most INNER·κ (|∇d| / L)², a point of the arm
moving at most about L per radian.

**Why the curvature rises again inside s/2.** Where another term pulls a link back toward an
obstacle (a rest posture), the link settles where the barrier's push along the self-motion,
φ'(d) Nᵀ∇d, meets that pull, and where the self-motion moves the link slowly (small Nᵀ∇d) only a
push that grows fast near the obstacle holds it off. With the curvature flat at C past s/2 (the
barrier before the rise, κ = 50), |φ'| at 2 cm was C(s − d − a/2) = 0.055 C [1/m] at s = 0.1 m,
and the UR5 kept none of its thirteen scenes 2 cm clear of the criterion's hulls; raising κ stiffened the barrier through
its whole zone and cost the Panda its tracking and torque while the UR5 still fell short. The
rise leaves every pair farther than s/2 as it was, so a run whose links stay s/2 clear runs as
before bit for bit, and makes the push 2.8 times larger at 2 cm (0.155 C) and 3.7 times at
contact (0.275 C). INNER = 6 and RISE = 0.2 are the measured compromise: at INNER = 4 the UR5
held 7 of its 13 scenes, at 6 11; at 8 a random arm's run whose link spent most of it within s/2
of a sphere diverged (its networks' weights grew lap after lap); at 6 and 8 a Panda run that
starts 4 cm from a sphere clips its torque while its tool converges, at 4 it does not
(``benchmarks/clearance_scenes.py``; the figures are in docs/strategies.md). The barrier's
curvature raises J_h along a run, and with it the h rows' λ·dt; the h rows' K_v schedule
(:mod:`nnac.control.gain_schedule`) holds the rows' rate there.

∇Ω = Σ φ'(d) ∇d and ∇²Ω = Σ φ''(d) ∇d ∇dᵀ + φ'(d) ∇²d, with ∇d and ∇²d from the witness points
and their features (:mod:`nnac.model.distance_derivatives`): exact where the nearest features of
both shapes stay the same, d > 0 and ρ (the distance between the features' cores: for a sphere
obstacle its centre's distance to the link's nearest point) is at least :data:`FLOOR_SHARE`·s;
below that the curvature term across the normal divides by FLOOR_SHARE·s instead of ρ (a
vertex of a link within a centimetre of a box obstacle's edge, two links' vertices; the
difference is at most ‖J‖²(1/ρ − 1/(FLOOR_SHARE·s)), J the core's Jacobian).
:meth:`DistanceBarrier.hessian` and :meth:`DistanceBarrier.hessian_at` give that ∇²Ω.

**What J_h is built from.** A polytope's distance (a hull's, a box's) is only once continuously
differentiable: where the nearest features change (a witness point crossing from a face onto an
edge) ∇²d jumps by up to ‖J‖²/ρ, and φ'(d)∇²d with it. Built from ∇²Ω, J_h jumped by as much as
its own size from one 1 ms step to the next as a link slid past a sphere, and at barriers strong
enough for the UR5 the loop chattered into the torque limits (``benchmarks/clearance_scenes.py
--clearance '{"weight": 1.2, "hessian": "exact"}'``, κ = 60). So by default (``hessian="plane"``)
J_h is built from the *witness plane's* Hessian, Σ φ''(d)∇d∇dᵀ + φ'(d) n·W: the Hessian of
n·(p₂ − p₁) with the normal n held fixed in the world and both witness points p_i held on their
bodies (W their second derivatives in q). It has the same value and gradient as d at q, and it
moves continuously with the witness points; it leaves out the curvature across the normal and the
features' turning. h = Nᵀ∇Ω and its zeros (the criterion's minima along the self-motion) are
exact; J_h q̇, the loop's ḣ, differs from the rate of h by Nᵀ Σ φ'(d)(∇²d − n·W) q̇, which vanishes
as the arm comes to rest. ``hessian="exact"`` builds J_h from ∇²Ω. Only the pairs within s cost
anything beyond the broad phase; Ω, ∇Ω and the Hessian J_h is built from are computed together,
once per state
(:meth:`~nnac.tasks.criteria.RedundancyCriterion.terms_at`).
"""

from __future__ import annotations

from abc import abstractmethod

import numpy as np
import pinocchio as pin

from nnac.exceptions import ConfigurationError
from nnac.model.collision import CollisionModel
from nnac.model.distance_derivatives import Contacts, add_contacts, gather
from nnac.model.distance_kernel import barrier
from nnac.model.reach import reach
from nnac.tasks.criteria.arm_criterion import ArmCriterion

#: κ [-]: the barrier's curvature at d = s/2 is C = κ / L² [1/m²], its largest INNER·C (see the
#: module docstring).
STIFFNESS = 50.0
#: The barrier's ramp a, as a share of s [-]: its curvature rises from 0 at d = s to C at d = s − a.
RAMP = 0.5
#: The rise b, as a share of s [-], over which the curvature climbs on from C to C_in (below).
RISE = 0.2
#: C_in / C [-]: the barrier's curvature from d = s − a − b on, inside an obstacle too.
INNER = 6.0
#: The least ρ the distance Hessian's curvature term divides by, as a share of s [-].
FLOOR_SHARE = 0.1
#: The default safety distance s [m], and the largest accepted.
SAFETY = 0.1
LARGEST_SAFETY = 1.0
#: The Hessians J_h may be built from: the witness plane's (the default) or the exact ∇²Ω.
HESSIANS = ("plane", "exact")


def _real(value) -> float | None:
    """``value`` as a float where it is a real number (an int, a float, a NumPy one; not a bool),
    else None (an int beyond any float too)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        return None
    try:
        return float(value)
    except OverflowError:
        return None


def check_safety(value, where: str) -> float:
    """A safety distance [m]: a number in (0, :data:`LARGEST_SAFETY`].

    Raises:
        ConfigurationError: naming ``where`` and the value.
    """
    number = _real(value)
    if number is None or not 0.0 < number <= LARGEST_SAFETY:
        raise ConfigurationError(
            where, f"safety must be a distance in (0, {LARGEST_SAFETY:g}] m, got {value!r}"
        )
    return number


def check_inner(value, where: str) -> float:
    """C_in / C [-], the barrier's inner curvature over its curvature at s/2: a number ≥ 1 (1 keeps
    the curvature flat at C from s/2 on, the barrier before its rise).

    Raises:
        ConfigurationError: naming ``where`` and the value.
    """
    number = _real(value)
    if number is None or not (np.isfinite(number) and number >= 1.0):
        raise ConfigurationError(where, f"inner must be a number ≥ 1, got {value!r}")
    return number


def check_stiffness(value, where: str) -> float:
    """κ [-], the barrier's stiffness (:data:`STIFFNESS`): a finite number > 0.

    Raises:
        ConfigurationError: naming ``where`` and the value.
    """
    number = _real(value)
    if number is None or not (np.isfinite(number) and number > 0.0):
        raise ConfigurationError(where, f"stiffness must be a number > 0, got {value!r}")
    return number


def check_hessian(value, where: str) -> str:
    """The Hessian J_h is built from: one of :data:`HESSIANS`.

    Raises:
        ConfigurationError: naming ``where`` and the value.
    """
    if not (isinstance(value, str) and value in HESSIANS):
        raise ConfigurationError(
            where, f"hessian must be one of {', '.join(map(repr, HESSIANS))}, got {value!r}"
        )
    return value


class DistanceBarrier(ArmCriterion):
    """Ω = Σ φ(d) over some pairs of a collision model (see the module docstring).

    Args:
        robot: The arm.  collision: its :class:`~nnac.model.collision.CollisionModel`.
        pairs: The pairs barred, indices into the model's pairs, (P,).
        safety: s [m].  stiffness: κ [-], > 0.
        hessian: What J_h is built from: ``"plane"``, the witness-plane Hessian (continuous where
            the nearest features change), or ``"exact"``, ∇²Ω (the module docstring).
        inner: C_in / C [-], ≥ 1 (:data:`INNER`; :func:`check_inner`).

    Attributes:
        notes: One-line remarks for the run's notes (an approximated arm, pairs left out).
    """

    def __init__(self, robot, collision: CollisionModel, pairs, safety: float, stiffness: float,
                 hessian: str = "plane", inner: float = INNER):  # fmt: skip
        super().__init__(robot.task_kinematics)
        self.hessian_kind = check_hessian(hessian, type(self).__name__)
        self._plane = self.hessian_kind == "plane"
        self.collision = collision
        self.pairs = np.asarray(pairs, dtype=np.int64)
        self.safety = float(safety)
        self.stiffness = check_stiffness(stiffness, type(self).__name__)
        self.inner = check_inner(inner, type(self).__name__)
        self.length = float(reach(robot)[1])
        outer = self.stiffness / self.length**2
        self._barrier = (self.safety, RAMP * self.safety, outer, RISE * self.safety,
                         self.inner * outer)  # fmt: skip
        self._floor = FLOOR_SHARE * self.safety  # the least ρ the Hessian divides by
        self._collision_data = collision.data()
        self._contacts = Contacts(len(self.pairs))
        self._state = [None, None]  # the last state evaluated, exact and witness-plane
        self._terms = [None, None]  # and its Ω, ∇Ω and Hessian (exact, witness-plane)
        self.notes: tuple[str, ...] = ()

    def barrier(self, distance: float) -> tuple[float, float, float]:
        """φ(d) [-], φ'(d) [1/m] and φ''(d) [1/m²] for a distance d [m] (the module docstring)."""
        return barrier(float(distance), *self._barrier)

    def contacts(self, arm):
        """The pairs' contacts within the safety distance at the arm's state."""
        return self.collision.contacts(arm.data, self._collision_data, self.pairs, self.safety)

    def _evaluate(self, arm, plane: bool = False):
        """Ω, ∇Ω (n,) and ∇²Ω (n, n) at the state, computed once per state: the exact ∇²Ω, or
        with ``plane`` the witness-plane Hessian J_h is built from (the module docstring)."""
        if arm is self._state[plane]:
            return self._terms[plane]
        gradient, hessian = np.zeros(self.n), np.zeros((self.n, self.n))
        collision, data, contacts = self.collision, self._collision_data, self._contacts
        near = collision.near(arm.data, data, self.pairs, self.safety, arm.q)
        value = 0.0
        if near.size and gather(collision, data, near, self.safety, contacts):
            value = add_contacts(arm, collision, data, contacts, gradient, hessian, self._floor,
                                 self._barrier, plane)  # fmt: skip
        self._state[plane], self._terms[plane] = arm, (value, gradient, hessian)
        return self._terms[plane]

    def terms_at(self, arm, hessian: bool = True):
        """Ω, ∇Ω (n,) and the Hessian (n, n) J_h is built from: the witness plane's unless
        :attr:`hessian_kind` is ``"exact"`` (the module docstring)."""
        value, gradient, curvature = self._evaluate(arm, plane=self._plane)
        return value, gradient.copy(), (curvature.copy() if hessian else None)

    def value_at(self, arm) -> float:  # the same from either evaluation: share terms_at's
        return float(self._evaluate(arm, plane=self._plane)[0])

    def gradient_at(self, arm) -> np.ndarray:
        return self._evaluate(arm, plane=self._plane)[1].copy()

    def hessian_at(self, arm) -> np.ndarray:
        """The exact ∇²Ω (n, n) at ``arm``, wherever the nearest features stay the same."""
        return self._evaluate(arm)[2].copy()

    def hessian_along_at(self, arm, directions: np.ndarray) -> np.ndarray:
        """The Hessian J_h is built from (:meth:`terms_at`'s) times D (n, r), (n, r): what the
        augmented task asks of a barrier inside a sum whose other terms have no Hessian of their
        own (it then differences those along N)."""
        return self._evaluate(arm, plane=self._plane)[2] @ np.asarray(directions, dtype=float)

    def plane_hessian_at(self, arm) -> np.ndarray:
        """The witness-plane Hessian (n, n) at ``arm`` (the module docstring): what J_h is built
        from unless :attr:`hessian_kind` is ``"exact"``."""
        return self._evaluate(arm, plane=True)[2].copy()

    def values(self, qs: np.ndarray) -> np.ndarray:
        """Ω at each row of ``qs`` (N, n) [rad], (N,): the joint placements alone at each (no
        Jacobian or derivative is needed for Ω)."""
        model, data = self.kinematics.model, self.kinematics.model.createData()
        out = np.zeros(len(qs))
        for k, q in enumerate(np.asarray(qs, dtype=float)):
            pin.forwardKinematics(model, data, q)
            found = self.collision.contacts(data, self._collision_data, self.pairs, self.safety)
            out[k] = sum(self.barrier(contact.distance)[0] for contact in found)
        return out

    def barrier_dict(self) -> dict:
        """The barrier's figures for a subclass's :meth:`to_dict`."""
        return {"safety": self.safety, "stiffness": self.stiffness, "inner": self.inner,
                "length_m": self.length, "hessian": self.hessian_kind}  # fmt: skip

    @abstractmethod
    def to_dict(self) -> dict:
        """A JSON-serialisable description: the subclass's kind, pairs and :meth:`barrier_dict`."""
