"""Concepts and memberships are formed and tested in memory, and the store resolves them to ids."""

from __future__ import annotations

import pytest

from kb.errors import KnowledgeBaseError, RecordError
from kb.ontology import (
    Concept,
    EndReason,
    Label,
    Membership,
    Run,
    Shape,
    SituatedView,
    Tracker,
)
from kb.store import KnowledgeBase


def _shape(tracker: int, mu: float) -> Shape:
    views = tuple(
        SituatedView(tracker, 0.1 * i, (1.0, 2.0 + i), 0.5, (0, 1, 2), (1.5, 2.5, 8.0))
        for i in range(2)
    )
    return Shape(tracker, views, mu)


def _learned() -> tuple[Shape, Shape, Concept, list[Membership]]:
    """What a learner would form without a store: a prototype, a member, their concept."""
    prototype, other = _shape(1, 0.01), _shape(2, 0.03)
    concept = Concept("shape", prototype, 0.02)
    members = [Membership(prototype, concept, 0.0), Membership(other, concept, 0.015)]
    return prototype, other, concept, members


def test_a_concept_is_formed_without_a_store() -> None:
    prototype, other, concept, members = _learned()
    assert concept.prototype is prototype and concept.prototype_id is None
    assert [m.distance for m in members if m.concept == concept] == [0.0, 0.015]
    assert Concept("shape", 7).prototype_id == 7
    assert Concept("shape", Shape(1, (), 0.0, id=4)).prototype_id == 4
    with pytest.raises(RecordError, match="a concept's prototype must be a Shape or its id"):
        Concept("shape", "4")  # type: ignore[arg-type]
    with pytest.raises(RecordError, match="a membership's concept must be a Concept or its id"):
        Membership(1, True, 0.0)  # type: ignore[arg-type]
    with pytest.raises(RecordError, match="a concept's eta must be positive, actual value: 0"):
        Concept("shape", prototype, 0.0)
    with pytest.raises(RecordError, match="a membership's distance must not be negative"):
        Membership(other, concept, -0.1)


def test_records_in_memory_are_asserted_as_ids(kb: KnowledgeBase) -> None:
    prototype, other, concept, members = _learned()
    run = kb.begin_run(Run("recycle-bin"))
    kb.assert_trackers(run, [Tracker(1, 0.0, 5.0, EndReason.END_OF_RUN), Tracker(2, 1.0)])
    shape_ids = kb.assert_shapes(run, [prototype, other])
    (concept_id,) = kb.assert_concepts([concept])
    kb.assert_memberships(members)
    kb.assert_labels([Label("recycle-bin", concept)])
    assert kb.concepts() == (Concept("shape", shape_ids[0], 0.02, id=concept_id),)
    assert kb.memberships(concept_id) == (
        Membership(shape_ids[0], concept_id, 0.0),
        Membership(shape_ids[1], concept_id, 0.015),
    )
    assert kb.label("recycle-bin") == Label("recycle-bin", concept_id)
    stored = kb.shapes(run)  # records read back carry their ids: they resolve as themselves
    kb.assert_memberships([Membership(stored[1], kb.concepts()[0], 0.012)])
    assert kb.memberships(concept_id)[1] == Membership(shape_ids[1], concept_id, 0.012)


def test_an_unstored_record_is_refused_and_nothing_written(kb: KnowledgeBase) -> None:
    prototype, other, concept, _ = _learned()
    run = kb.begin_run(Run("recycle-bin"))
    kb.assert_trackers(run, [Tracker(1, 0.0), Tracker(2, 0.0)])
    kb.assert_shapes(run, [prototype])
    with pytest.raises(KnowledgeBaseError) as error:
        kb.assert_concepts([concept, Concept("shape", other)])
    assert str(error.value) == (
        "a concept's prototype must be a stored shape (assert it first), actual value: an "
        "unstored shape of tracker 2 in concept 1 of the batch (shape, prototype an unstored "
        "shape of tracker 2)"
    )
    with pytest.raises(KnowledgeBaseError, match="a membership's concept must be stored"):
        kb.assert_memberships([Membership(prototype, concept, 0.0)])
    with pytest.raises(KnowledgeBaseError, match="a concept's prototype must be a stored shape"):
        kb.assert_concepts([Concept("shape", Shape(1, (), 0.0, id=99))])
    counts = kb.counts()
    assert (counts["concepts"], counts["memberships"]) == (0, 0)
