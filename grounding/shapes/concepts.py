"""Concepts (Eq 9-10): stable shape percepts, clustered by their distance to a prototype.

Eq 10: a concept sigma[q'] is the set of percepts within ``eta`` of its prototype q'. Shapes are
taken one at a time, in the order given: a shape joins the concept whose prototype is nearest, if
that distance is at most ``eta``; otherwise it starts a new concept with itself as the prototype
(at distance 0). Eq 9: a shape is a candidate for a concept only when it is stable in time, i.e.
the shape made from its earlier views is within ``eta`` of the shape made from all of them.

The learner works on plain in-memory objects (shapes by their index in the caller's list);
``to_records`` turns them into the KB's ``Concept`` and ``Membership`` records once the shapes
have ids.
"""

from __future__ import annotations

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


@dataclass
class ShapeConcept:
    """One concept: its prototype (an index into the shapes) and its members with distances."""

    prototype: int
    eta: float
    members: list[tuple[int, float]] = field(default_factory=list)


@dataclass
class ConceptLearner:
    """Forms concepts from shapes, one at a time, by Eq 10 (module doc).

    Args:
        eta: the threshold of Eq 10.
        distance: d(i, j) between the shapes at indices i and j (a cached matrix in the
            experiment, ``grounding.shapes.shape_search.distance`` on live shapes otherwise).
    """

    eta: float
    distance: Distance
    concepts: list[ShapeConcept] = field(default_factory=list)

    def __post_init__(self) -> None:
        if not self.eta > 0:
            raise ShapeError(f"a concept's eta must be positive, actual value: {self.eta}")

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
        if k >= 0 and d <= self.eta:
            self.concepts[k].members.append((shape, d))
            return k, d, False
        self.concepts.append(ShapeConcept(shape, self.eta, [(shape, 0.0)]))
        return len(self.concepts) - 1, 0.0, True


def form_concepts(shapes: Sequence[ShapeModel], eta: float) -> list[ShapeConcept]:
    """Eq 10 over live shapes, in order (``grounding.shapes.shape_search.distance`` between them)."""
    learner = ConceptLearner(eta, lambda i, j: distance(shapes[i], shapes[j]))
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
    records = [Concept("shape", shape_ids[c.prototype], c.eta) for c in concepts]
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
