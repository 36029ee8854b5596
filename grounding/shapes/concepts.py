"""Concepts (Eq 9-10): stable shape percepts, clustered by their distance to a prototype.

Eq 10: a concept sigma[q'] is the set of percepts within ``eta`` of its prototype q'. Shapes are
taken one at a time, in the order given: a shape joins the concept whose prototype is nearest, if
that distance is at most ``eta``; otherwise it starts a new concept with itself as the prototype
(at distance 0). A concept may also bound the *inconsistency ratio* to its prototype by ``rho``
(``inconsistency_ratio``): d = mu(A u T(B)) is the mean of A's own inconsistency, B's, and the
cross part (A's readings against T(B)'s views and back); the ratio is the cross part's mean over
the two shapes' own means, about 1 for one object seen twice whatever the noise, and above it for
two near neighbours whose d is no larger than two noisy shapes' of one kind. With ``rho`` a
shape joins when d <= eta (then a loose outer bound) and the ratio <= rho.

Eq 9: a shape is a candidate for a concept only when it is stable in time, i.e.
the shape made from its earlier views is within ``eta`` of the shape made from all of them.

The learner works on plain in-memory objects (shapes by their index in the caller's list);
``to_records`` turns them into the KB's ``Concept`` and ``Membership`` records once the shapes
have ids.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from grounding.shapes.shape import ShapeConfig, ShapeModel, consistent_shape
from grounding.shapes.shape_search import distance
from kb.errors import ShapeError
from kb.ontology import Concept, Membership, SituatedView

ETA_PAPER = 0.02
"""The paper's threshold (Eq 10): in our normalisation, m^2 per reading and view pair."""

Distance = Callable[[int, int], float]
"""d between the shapes at two indices of the caller's list."""
Ratio = Callable[[int, int, float], float]
"""The inconsistency ratio of the shapes at two indices of the caller's list, given their d."""

_DISTANCE_POINTS = ShapeConfig().distance_points


def own_terms(shape: ShapeModel) -> tuple[float, int, int, int]:
    """(own sum of squares, own pairs, readings, views) of the shape as d uses it (thinned)."""
    thin = shape.thinned(_DISTANCE_POINTS)
    return thin.sum_sq, thin.pairs, thin.points.shape[0], thin.n_views


def cross_part(d: float, a: tuple, b: tuple) -> float:
    """The cross part's mean of d = mu(A u T(B)): A's readings against T(B)'s views and back, per
    reading-view pair, without either shape's own inconsistency (m^2); ``a``, ``b``: ``own_terms``."""
    sa, pa, na, va = a
    sb, pb, nb, vb = b
    cross_pairs = na * vb + nb * va
    if not math.isfinite(d):
        return math.inf
    return max(0.0, d * (pa + pb + cross_pairs) - sa - sb) / cross_pairs


def inconsistency_ratio(d: float, a: tuple, b: tuple) -> float:
    """The cross part's mean of d = mu(A u T(B)) over the two shapes' own means (module doc);
    ``a``, ``b``: ``own_terms`` of the two shapes."""
    own = (a[0] + b[0]) / max(1, a[1] + b[1])
    return cross_part(d, a, b) / max(own, 1e-12)


def ratio_of(shapes: Sequence[ShapeModel]) -> Ratio:
    """``inconsistency_ratio`` between the caller's shapes by index (their terms computed once)."""
    terms: dict[int, tuple[float, int, int, int]] = {}

    def ratio(i: int, j: int, d: float) -> float:
        for k in (i, j):
            if k not in terms:
                terms[k] = own_terms(shapes[k])
        return inconsistency_ratio(d, terms[i], terms[j])

    return ratio


@dataclass
class ShapeConcept:
    """One concept: its prototype (an index into the shapes) and its members with distances."""

    prototype: int
    eta: float
    members: list[tuple[int, float]] = field(default_factory=list)
    rho: float = math.inf
    """The bound on a member's inconsistency ratio to the prototype (inf: none)."""


@dataclass
class ConceptLearner:
    """Forms concepts from shapes, one at a time, by Eq 10 (module doc).

    Args:
        eta: the threshold of Eq 10.
        distance: d(i, j) between the shapes at indices i and j (a cached matrix in the
            experiment, ``grounding.shapes.shape_search.distance`` on live shapes otherwise).
        rho: the bound on the inconsistency ratio of new concepts (inf: Eq 10 alone); each
            concept keeps its own (``ShapeConcept.rho``).
        ratio: the inconsistency ratio of the shapes at i and j given their d (``ratio_of``);
            needed when any concept has a finite rho.
    """

    eta: float
    distance: Distance
    concepts: list[ShapeConcept] = field(default_factory=list)
    rho: float = math.inf
    ratio: Ratio | None = None

    def __post_init__(self) -> None:
        if not self.eta > 0:
            raise ShapeError(f"a concept's eta must be positive, actual value: {self.eta}")
        if not self.rho > 0:
            raise ShapeError(f"a concept's rho must be positive, actual value: {self.rho}")
        if math.isfinite(self.rho) and self.ratio is None:
            raise ShapeError(f"a concept's rho ({self.rho}) needs the ratio of the shapes")

    def nearest(self, shape: int) -> tuple[int, float]:
        """The index of the concept with the nearest prototype and that distance (-1, inf if none)."""
        best, best_d = -1, float("inf")
        for k, concept in enumerate(self.concepts):
            d = self.distance(shape, concept.prototype)
            if d < best_d:
                best, best_d = k, d
        return best, best_d

    def add(self, shape: int) -> tuple[int, float, bool]:
        """Add a shape: (its concept's index, its distance to the prototype, whether it is new)."""
        k, d = self.nearest(shape)
        if k >= 0 and self.admits(self.concepts[k], shape, d):
            self.concepts[k].members.append((shape, d))
            return k, d, False
        self.concepts.append(ShapeConcept(shape, self.eta, [(shape, 0.0)], self.rho))
        return len(self.concepts) - 1, 0.0, True

    def admits(self, concept: ShapeConcept, shape: int, d: float) -> bool:
        """Whether ``concept`` takes ``shape`` at distance ``d`` to its prototype: d within its
        eta and, when it has a finite rho, the inconsistency ratio within rho."""
        if not d <= concept.eta:
            return False
        if not math.isfinite(concept.rho):
            return True
        if self.ratio is None:
            raise ShapeError(f"a concept's rho ({concept.rho}) needs the ratio of the shapes")
        return self.ratio(shape, concept.prototype, d) <= concept.rho


def form_concepts(
    shapes: Sequence[ShapeModel], eta: float, rho: float = math.inf
) -> list[ShapeConcept]:
    """Eq 10 over live shapes, in order (``grounding.shapes.shape_search.distance`` between them),
    with the inconsistency ratio bounded by ``rho`` when it is finite."""
    learner = ConceptLearner(
        eta, lambda i, j: distance(shapes[i], shapes[j]), rho=rho, ratio=ratio_of(shapes)
    )
    for index in range(len(shapes)):
        learner.add(index)
    return learner.concepts


def is_stable(
    views: Sequence[SituatedView], eta: float, config: ShapeConfig | None = None
) -> tuple[bool, float]:
    """Eq 9 for a shape percept: (d(shape of its first half of views, shape of all) <= eta, d)."""
    views = tuple(views)
    half = max(2, len(views) // 2)
    early = consistent_shape(views[:half], config)
    full = consistent_shape(views, config)
    d = distance(early, full, config)
    return d <= eta, d


def to_records(
    concepts: Sequence[ShapeConcept], shape_ids: Sequence[int]
) -> tuple[list[Concept], list[list[tuple[int, float]]]]:
    """The KB's ``Concept`` records (prototype = the stored shape's id) and, per concept, its
    members as (stored shape id, distance), to become ``Membership`` records once the concepts
    have ids (``memberships``)."""
    records = [
        Concept("shape", shape_ids[c.prototype], c.eta, rho=stored_rho(c.rho)) for c in concepts
    ]
    members = [[(shape_ids[i], float(d)) for i, d in c.members] for c in concepts]
    return records, members


def memberships(
    concept_ids: Sequence[int], members: Sequence[Sequence[tuple[int, float]]]
) -> list[Membership]:
    """``Membership`` records of stored concepts (``to_records``'s members, by concept id)."""
    return [
        Membership(shape, concept, distance)
        for concept, group in zip(concept_ids, members, strict=True)
        for shape, distance in group
    ]


def stored_rho(rho: float) -> float | None:
    """A concept's rho as the KB stores it (None: no bound)."""
    return float(rho) if math.isfinite(rho) else None
