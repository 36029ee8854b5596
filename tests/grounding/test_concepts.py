"""Concepts (Eq 9-10): a shape joins the nearest prototype within eta, or starts a concept."""

from __future__ import annotations

import numpy as np
import pytest

from grounding.shapes.concepts import (
    ConceptLearner,
    form_concepts,
    is_stable,
    memberships,
    to_records,
)
from grounding.shapes.shape import consistent_shape
from kb.errors import ShapeError
from ontogeny.experiments.synthetic_views import circle_views
from sim.sensors import Pose


def _matrix() -> np.ndarray:
    # Shapes 0, 1, 3 are alike; 2 and 4 alike; 5 alone.
    d = np.full((6, 6), 1.0)
    for group in ((0, 1, 3), (2, 4)):
        for i in group:
            for j in group:
                d[i, j] = 1e-5
    np.fill_diagonal(d, 0.0)
    return d


def test_eq10_joins_within_eta_and_starts_new_concepts_otherwise() -> None:
    d = _matrix()
    learner = ConceptLearner(1e-3, lambda i, j: float(d[i, j]))
    added = [learner.add(i) for i in range(6)]
    assert [new for _, _, new in added] == [True, False, True, False, False, True]
    assert [c.prototype for c in learner.concepts] == [0, 2, 5]
    assert learner.concepts[0].members == [(0, 0.0), (1, 1e-5), (3, 1e-5)]
    # A tighter eta: every shape its own concept.
    tight = ConceptLearner(1e-6, lambda i, j: float(d[i, j]))
    for i in range(6):
        tight.add(i)
    assert len(tight.concepts) == 6


def test_eta_must_be_positive() -> None:
    with pytest.raises(ShapeError, match="eta must be positive, actual value: 0"):
        ConceptLearner(0, lambda i, j: 0.0)


def test_records_carry_stored_ids() -> None:
    d = _matrix()
    learner = ConceptLearner(1e-3, lambda i, j: float(d[i, j]))
    for i in range(6):
        learner.add(i)
    concepts, members = to_records(learner.concepts, [10, 11, 12, 13, 14, 15])
    assert [c.prototype for c in concepts] == [10, 12, 15]
    assert [shape for shape, _ in members[0]] == [10, 11, 13]
    records = memberships([7, 8, 9], members)
    assert [(m.shape, m.concept) for m in records[:3]] == [(10, 7), (11, 7), (13, 7)]


def test_live_shapes_form_one_concept_per_kind() -> None:
    shapes = [
        consistent_shape(circle_views(kind, Pose(x, 0.0, x), n_views=10, rng=seed))
        for seed, (kind, x) in enumerate(
            [("box-small", 0.0), ("box-long", 1.0), ("box-small", 2.0), ("box-long", 3.0)]
        )
    ]
    concepts = form_concepts(shapes, 1e-4)
    assert [sorted(i for i, _ in c.members) for c in concepts] == [[0, 2], [1, 3]]


def test_a_shape_is_stable_in_time() -> None:
    views = circle_views("recycle-bin", n_views=12, rng=0)
    stable, d = is_stable(views, 1e-4)
    assert stable and d < 1e-4


def test_the_ratio_rule_tells_near_neighbours_apart_that_one_eta_merges() -> None:
    """A cylinder 25 % larger and the hexagon (synthetic occasions, 1 cm noise): d across them
    (1.0-1.5e-5 m^2) is within an eta calibrated on the catalogue, so Eq 10 makes one concept of
    six shapes; bounding the inconsistency ratio (about 1 within a kind, above 1.9 across) makes
    two, each of its own kind's three."""
    import math

    from grounding.shapes.concepts import ConceptLearner, form_concepts, ratio_of
    from ontogeny.experiments.near_neighbours import scaled, synthetic_shape
    from sim.objects import CATALOGUE

    big = scaled(CATALOGUE["cylinder"], 1.25, "cylinder-125")
    shapes = [synthetic_shape(big, s) for s in (0, 1, 2)]
    shapes += [synthetic_shape(CATALOGUE["hexagon"], s) for s in (10, 11, 12)]
    merged = form_concepts(shapes, 1.5e-5)
    assert [[m for m, _ in c.members] for c in merged] == [[0, 1, 2, 3, 4, 5]]
    apart = form_concepts(shapes, 6e-5, rho=1.9)
    assert [[m for m, _ in c.members] for c in apart] == [[0, 1, 2], [3, 4, 5]]
    assert all(c.rho == 1.9 for c in apart)
    # each concept keeps its own bound: one without rho takes what is within its eta
    learner = ConceptLearner(6e-5, lambda i, j: 1e-5, rho=1.9, ratio=ratio_of(shapes))
    learner.add(0)
    learner.concepts[0].rho = math.inf
    assert learner.add(3)[2] is False
    with pytest.raises(ShapeError, match="needs the ratio"):
        ConceptLearner(6e-5, lambda i, j: 1e-5, rho=1.9)
