"""Pushability in the KB: the push action's record per concept or label, and the planner's query."""

from __future__ import annotations

import pytest

from kb.errors import KnowledgeBaseError
from kb.ontology import (
    Action,
    Behaviour,
    Concept,
    Context,
    ControlLaw,
    Description,
    Label,
    Run,
    Shape,
    Tracker,
)
from kb.pushability import Pushability
from kb.store import KnowledgeBase

PUSH = Action(
    Description("loc", Behaviour.DIR, 0.15, "head", 0.3),
    Context(),
    ControlLaw(0.2, 0.0),
    0.7,
    0.7,
    0.95,
)


def test_records_by_label_sum_and_answer_the_planners_question(kb_url: str):
    with KnowledgeBase.open(kb_url) as kb:
        (action,) = kb.assert_actions([PUSH])
        kb.assert_pushability(
            [Pushability("crate", 20, 1, "truth"), Pushability("recycle-bin", 10, 9, "truth")],
            action_id=action,
        )
        kb.assert_pushability([Pushability("crate", 10, 0, "truth")])
        assert kb.pushable("crate") == (30, pytest.approx(1 / 30))
        assert kb.pushable("recycle-bin") == (10, pytest.approx(0.9))
        assert kb.pushable("never-seen") == (0, None)
        columns, rows = kb.query(
            "SELECT label, pushes, moved, moved_share FROM v_pushability ORDER BY label"
        )
        assert rows == [("crate", 30, 1, pytest.approx(1 / 30)), ("recycle-bin", 10, 9, 0.9)]
        assert {r.subject: r.pushes for r in kb.pushability()} == {"crate": 30, "recycle-bin": 10}


def test_a_concept_is_found_by_its_id_and_by_its_label(kb_url: str):
    with KnowledgeBase.open(kb_url) as kb:
        run = kb.begin_run(Run("test", 0))
        kb.assert_trackers(run, [Tracker(1, 0.0)])
        (shape,) = kb.assert_shapes(run, [Shape(1, (), 0.0)])
        (concept,) = kb.assert_concepts([Concept("shape", shape)])
        kb.assert_labels([Label("crate", concept)])
        kb.assert_pushability([Pushability(concept, 8, 0)])
        kb.assert_pushability([Pushability("crate", 2, 1, "truth")])
        assert kb.pushable(concept) == (10, pytest.approx(0.1))
        assert kb.pushable("crate") == (10, pytest.approx(0.1))
        # the robot's own pushes apart from the experimenter's truth-keyed record
        assert kb.pushable("crate", source="robot") == (8, pytest.approx(0.0))
        assert kb.pushable("crate", source="truth") == (2, pytest.approx(0.5))
        assert kb.pushable(concept, source="nobody") == (0, None)


@pytest.mark.parametrize(
    ("record", "message"),
    [
        (Pushability("crate", 3, 4), "cannot have moved more often than it pushed"),
        (Pushability("crate", -1, 0), "pushes must be a whole number >= 0, actual value: -1"),
        (Pushability("", 3, 1), "subject must be a concept id or a non-empty label"),
        (Pushability(1.5, 3, 1), "actual value: 1.5"),  # type: ignore[arg-type]
    ],
)
def test_a_bad_record_is_one_clear_error_and_nothing_is_written(kb_url: str, record, message):
    with KnowledgeBase.open(kb_url) as kb:
        with pytest.raises(KnowledgeBaseError, match=message):
            kb.assert_pushability([Pushability("bin", 5, 5), record])
        assert kb.pushability() == ()
        with pytest.raises(KnowledgeBaseError, match="takes a concept id or a label"):
            kb.pushable(2.5)  # type: ignore[arg-type]
        with pytest.raises(KnowledgeBaseError, match="source must be a non-empty name"):
            kb.pushable("crate", source="")


def test_a_planner_is_told_why_not_to_push_a_heavy_concept():
    assert Pushability("crate", 31, 2).refusal() == (
        "'crate' is not pushable: the push action moved it in 2 of 31 tries (6 %, below 30 %)"
    )
    assert Pushability("recycle-bin", 26, 20).refusal() is None
    assert Pushability("crate", 3, 0).refusal() is None, "three tries say nothing yet"
