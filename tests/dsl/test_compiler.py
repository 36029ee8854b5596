"""Tests of dsl.compiler: sentences -> percept goals, names checked, meaningless values refused."""

from __future__ import annotations

import pytest

from dsl import Names, compile, compile_goals, compile_sentences, parse
from kb.errors import GoalError, GoalNameError, GoalSyntaxError, UnknownNameError
from kb.ontology import Label, PerceptGoal
from kb.ontology import Place as PlaceRecord


def loc(subject: str | int, target: tuple[float, float], tol: float = 0.15, kind: str = "label"):
    return PerceptGoal(subject, kind, "loc", "within", target, tol)  # type: ignore[arg-type]


def dist(subject: str | int, d: float = 1.0, kind: str = "label") -> PerceptGoal:
    return PerceptGoal(subject, kind, "dist", "<=", d, 0.0)  # type: ignore[arg-type]


def facing(subject: str | int, kind: str = "label") -> PerceptGoal:
    return PerceptGoal(subject, kind, "angle", "within", 90.0, 10.0)  # type: ignore[arg-type]


GOALS = [
    ("place recycle-bin at center", [loc("recycle-bin", (3.0, 2.0))]),
    ("place the recycle-bin at the center of the room", [loc("recycle-bin", (3.0, 2.0))]),
    ("push tracker 7 to (1, 3.5) within 20 cm", [loc(7, (1.0, 3.5), 0.2, "tracker")]),
    ("put concept 3 in (0, 0) within 5 mm", [loc(3, (0.0, 0.0), 0.005, "concept")]),
    ("move recycle-bin to (6, 4) within 0.5 m", [loc("recycle-bin", (6.0, 4.0), 0.5)]),
    ("face recycle-bin", [facing("recycle-bin")]),
    ("face tracker 12", [facing(12, "tracker")]),
    ("approach recycle-bin", [dist("recycle-bin")]),
    ("approach recycle-bin within 50 cm", [dist("recycle-bin", 0.5)]),
    ("approach concept 2 within 0.3", [dist(2, 0.3, "concept")]),
    (
        "define place dock at (1.5, 2)\npush recycle-bin to dock",
        [loc("recycle-bin", (1.5, 2.0))],
    ),
    (
        "define place center at (1, 1); place recycle-bin at center",  # a defined 'center' wins
        [loc("recycle-bin", (1.0, 1.0))],
    ),
    (
        "approach recycle-bin then face recycle-bin; place recycle-bin at center",
        [dist("recycle-bin"), facing("recycle-bin"), loc("recycle-bin", (3.0, 2.0))],
    ),
    ("# nothing to do\n", []),
]


@pytest.mark.parametrize(("text", "goals"), GOALS)
def test_sentences_compile_to_percept_goals(text: str, goals: list[PerceptGoal]) -> None:
    assert compile(parse(text)) == goals
    assert compile_goals(text) == goals  # text is parsed first


def test_the_issues_example_prints_in_the_papers_notation() -> None:
    [goal] = compile(parse("place recycle-bin at center"))
    assert str(goal) == "loc(tau_recycle-bin) within 0.15 of (3, 2)"


def test_then_keeps_its_steps_in_one_sentence() -> None:
    sentences = compile_sentences(
        "define place dock at (1, 1)\n"
        "approach recycle-bin\n"
        "  then push recycle-bin to dock then face recycle-bin\n"
        "face tracker 3"
    )
    assert sentences == [
        (dist("recycle-bin"), loc("recycle-bin", (1.0, 1.0)), facing("recycle-bin")),
        (facing(3, "tracker"),),
    ]


NAMES = Names(
    labels={"recycle-bin", "box"},
    places={"dock": (1.0, 1.0), "door": (5.5, 0.5)},
    room=(10.0, 8.0),
    concepts={1, 2},
)


def test_names_resolve_places_and_center() -> None:
    assert compile("place box at dock", NAMES) == [loc("box", (1.0, 1.0))]
    assert compile("place box at center", NAMES) == [loc("box", (5.0, 4.0))]  # the room's centre
    assert compile("place box at (9, 7)", NAMES) == [loc("box", (9.0, 7.0))]  # inside this room
    stored = Names(labels={"box"}, places={"center": (2.5, 1.8)})
    assert compile("place box at center", stored) == [loc("box", (2.5, 1.8))]
    given = Names(labels={"box"}, center=(2.9, 2.1), room=(-1.0, -1.0, 7.0, 5.0))
    assert compile("place box at center", given) == [loc("box", (2.9, 2.1))]


def test_names_from_the_knowledge_bases_records() -> None:
    names = Names.from_records(
        [Label("recycle-bin", 1)], [PlaceRecord("center", 2.8, 2.2), PlaceRecord("dock", 1, 1)]
    )
    assert names.labels == frozenset({"recycle-bin"})
    assert names.center == (2.8, 2.2)
    assert compile("place recycle-bin at center", names) == [loc("recycle-bin", (2.8, 2.2))]


def test_without_names_subjects_are_not_checked() -> None:
    assert compile("face anything-at-all") == [facing("anything-at-all")]


NAME_ERRORS = [
    (
        "place recycle-bn at center",
        1,
        7,
        "no concept is labelled 'recycle-bn'; did you mean 'recycle-bin'?",
    ),
    ("face box\napproach the bx", 2, 10, "no concept is labelled 'bx'; did you mean 'box'?"),
    (
        "approach chair",
        1,
        10,
        "no concept is labelled 'chair'; the known ones are 'box', 'recycle-bin'",
    ),
    ("place box at dok", 1, 14, "no place is named 'dok'; did you mean 'dock'?"),
    ("face concept 7", 1, 6, "no concept has the id 7; the known ones are '1', '2'"),
]


@pytest.mark.parametrize(("text", "line", "column", "message"), NAME_ERRORS)
def test_unknown_names_are_reported_at_their_position(
    text: str, line: int, column: int, message: str
) -> None:
    with pytest.raises(UnknownNameError) as caught:
        compile(parse(text), NAMES)
    error = caught.value
    assert isinstance(error, GoalNameError)
    assert (error.message, error.line, error.column) == (message, line, column)
    assert str(error).split("\n")[0] == f"line {line}, column {column}: {message}"


def test_an_unknown_name_carries_its_suggestions_and_a_caret() -> None:
    with pytest.raises(GoalNameError) as caught:
        compile("place recycle-bn at center", NAMES)
    assert caught.value.name == "recycle-bn"
    assert caught.value.suggestions == ("recycle-bin",)
    assert caught.value.context == "place recycle-bn at center\n      ^"


def test_an_empty_knowledge_base_knows_no_label() -> None:
    with pytest.raises(GoalNameError) as caught:
        compile("face box", Names())
    assert caught.value.message == "no concept is labelled 'box'; none are known yet"


def test_a_named_place_needs_a_definition_or_names() -> None:
    with pytest.raises(GoalNameError) as caught:
        compile("define place dock at (1, 1)\nplace box at dack")
    assert caught.value.message == "no place is named 'dack'; did you mean 'dock'?"
    assert (caught.value.line, caught.value.column) == (2, 14)


MEANING_ERRORS = [
    (
        "place box at (7, 2)",
        1,
        14,
        "point (7, 2) is outside the room, which spans x in [0, 6] and y in [0, 4]",
    ),
    (
        "define place far at (3, -0.5)",
        1,
        21,
        "point (3, -0.5) is outside the room, which spans x in [0, 6] and y in [0, 4]",
    ),
    (
        "place box at center within 0 cm",
        1,
        28,
        "the distance after 'within' must be positive and finite, actual value: 0 cm",
    ),
    (
        "approach box within -0.5",
        1,
        21,
        "the distance after 'within' must be positive and finite, actual value: -0.5",
    ),
    (
        "approach box within 1e999 m",
        1,
        21,
        "the distance after 'within' must be positive and finite, actual value: 1e999 m",
    ),
    ("place box at (3, two)", 1, 18, "a coordinate must be a number, actual value: 'two'"),
    ("place box at (1e999, 2)", 1, 15, "a coordinate must be finite, actual value: 1e999"),
    (
        "place box at dock\ndefine place dock at (1, 1)",
        1,
        14,
        "place 'dock' is used before it is defined, at line 2",
    ),
    (
        "define place dock at (1, 1)\ndefine place dock at (2, 2)",
        2,
        1,
        "place 'dock' is already defined, at line 1",
    ),
]


@pytest.mark.parametrize(("text", "line", "column", "message"), MEANING_ERRORS)
def test_meaningless_goals_are_goal_errors_at_their_position(
    text: str, line: int, column: int, message: str
) -> None:
    script = parse(text)  # parses: the error is one of meaning, not of syntax
    with pytest.raises(GoalError) as caught:
        compile(script)
    error = caught.value
    assert not isinstance(error, GoalSyntaxError)
    assert (error.message, error.line, error.column) == (message, line, column)
    assert str(error).split("\n")[0] == f"line {line}, column {column}: {message}"


def test_a_hand_made_tree_compiles_and_reports_without_context() -> None:
    from dsl import Distance, Face, LabelRef, Place, Point, Script

    assert compile(Script((Face(LabelRef("box")),))) == [facing("box")]
    with pytest.raises(GoalError) as caught:
        compile(Script((Place("place", LabelRef("box"), "at", Point(1.0, 1.0), Distance(-1.0)),)))
    assert str(caught.value) == (
        "the distance after 'within' must be positive and finite, actual value: -1"
    )


def test_bad_rooms_are_refused() -> None:
    with pytest.raises(ValueError, match=r"room must be \(width, height\) or"):
        Names(room=(1.0, 2.0, 3.0))
    with pytest.raises(ValueError, match="room must have a positive, finite extent"):
        Names(room=(0.0, 4.0))


def test_names_from_a_knowledge_base_include_its_concept_ids() -> None:
    from kb.ontology import Concept

    class FakeKB:
        def labels(self) -> list[Label]:
            return [Label("box", 4)]

        def places(self) -> list[PlaceRecord]:
            return [PlaceRecord("dock", 1.0, 1.0)]

        def concepts(self) -> list[Concept]:
            return [Concept("shape", 1, id=4), Concept("shape", 2, id=5)]

    names = Names.from_knowledge_base(FakeKB())
    assert names.concepts == frozenset({4, 5})
    assert compile("face concept 5; place box at dock", names) == [
        facing(5, "concept"),
        loc("box", (1.0, 1.0)),
    ]
    with pytest.raises(GoalNameError, match="no concept has the id 3; the known ones are '4', '5'"):
        compile("face concept 3", names)
