"""Tests of dsl.parser: the grammar's sentences, positions, and syntax errors in the language's words."""

from __future__ import annotations

import pytest

from dsl import (
    Approach,
    Center,
    ConceptRef,
    Define,
    Distance,
    Face,
    LabelRef,
    NamedPlace,
    Place,
    Point,
    Script,
    Sequence,
    TrackerRef,
    parse,
)
from kb.errors import GoalSyntaxError

BIN = LabelRef("recycle-bin")

SENTENCES = [
    ("face recycle-bin", Face(BIN)),
    ("Face The Recycle-Bin", Face(LabelRef("Recycle-Bin"))),
    ("face tracker 7", Face(TrackerRef(7))),
    ("face the concept 03", Face(ConceptRef(3))),
    ("approach recycle-bin", Approach(BIN)),
    ("approach the recycle-bin within 50 cm", Approach(BIN, Distance(50.0, "cm"))),
    ("approach recycle-bin within 0.5", Approach(BIN, Distance(0.5))),
    ("APPROACH recycle-bin WITHIN 500 MM", Approach(BIN, Distance(500.0, "mm"))),
    ("approach recycle-bin within 2 metres", Approach(BIN, Distance(2.0, "m"))),
    ("approach recycle-bin within 5m", Approach(BIN, Distance(5.0, "m"))),
    ("place recycle-bin at center", Place("place", BIN, "at", Center())),
    ("place recycle-bin at the centre", Place("place", BIN, "at", Center())),
    (
        "place the recycle-bin at the center of the room",
        Place("place", BIN, "at", Center()),
    ),
    ("put recycle-bin in dock", Place("put", BIN, "in", NamedPlace("dock"))),
    ("move recycle-bin to the dock", Place("move", BIN, "to", NamedPlace("dock"))),
    (
        "push tracker 7 to (3, 2) within 0.2 m",
        Place("push", TrackerRef(7), "to", Point(3.0, 2.0), Distance(0.2, "m")),
    ),
    ("place recycle-bin at (-1.5e0, +.5)", Place("place", BIN, "at", Point(-1.5, 0.5))),
    ("place recycle-bin at (x, 2)", Place("place", BIN, "at", Point("x", 2.0))),
    ("define place dock at (1.5, 2)", Define("dock", Point(1.5, 2.0))),
    ("define place center at (1, 1)", Define("center", Point(1.0, 1.0))),
    ("face center", Face(LabelRef("center"))),  # the contextual lexer: a label may be a keyword
    (
        "approach recycle-bin then face recycle-bin",
        Sequence((Approach(BIN), Face(BIN))),
    ),
]


@pytest.mark.parametrize(("text", "statement"), SENTENCES)
def test_sentences_parse_to_their_tree(text: str, statement: object) -> None:
    assert parse(text) == Script((statement,))  # type: ignore[arg-type]


def test_separators_comments_and_then_on_the_next_line() -> None:
    text = (
        "# the bin first\n"
        "approach recycle-bin   # get close\n"
        "  # still the same sentence\n"
        "  then face recycle-bin;; place recycle-bin at center\n"
        "\n"
        "face tracker 2;\n"
    )
    assert parse(text).statements == (
        Sequence((Approach(BIN), Face(BIN))),
        Place("place", BIN, "at", Center()),
        Face(TrackerRef(2)),
    )


def test_empty_and_comment_only_texts_are_empty_scripts() -> None:
    assert parse("") == Script(())
    assert parse("  # nothing\n;\n") == Script(())


def test_nodes_keep_their_line_and_column() -> None:
    script = parse("face x\n  push the recycle-bin to (3, 2) within 5 cm")
    push = script.statements[1]
    assert isinstance(push, Place)
    assert push.where == (2, 3)
    assert push.object.where == (2, 8)
    assert push.place.where == (2, 27)
    assert isinstance(push.place, Point) and push.place.coordinates_at == ((2, 28), (2, 31))
    assert push.within is not None and push.within.where == (2, 41)
    assert script.source.startswith("face x")


def test_equality_ignores_positions_but_not_content() -> None:
    assert parse("face  x") == parse("\n\nface x")
    assert parse("face x") != parse("face y")
    assert parse("put x at center") != parse("place x at center")  # the verb is kept


def test_distances_convert_to_metres() -> None:
    assert Distance(50.0, "cm").metres == 0.5
    assert Distance(15.0, "cm").metres == 0.15
    assert Distance(500.0, "mm").metres == 0.5
    assert Distance(0.3).metres == 0.3


# --- syntax errors ------------------------------------------------------------------------------

FACE_ONLY = "'face' takes an object only, such as 'face recycle-bin'"
APPROACH_ONLY = (
    "'approach' takes an object and a distance only, such as 'approach recycle-bin within 50 cm'"
)

SYNTAX_ERRORS = [
    ("plase recycle-bin at center", 1, 1, "unknown command 'plase'; did you mean 'place'?"),
    ("PLASE recycle-bin at center", 1, 1, "unknown command 'PLASE'; did you mean 'place'?"),
    (
        "go to dock",
        1,
        1,
        "unknown command 'go'; a goal begins with 'face', 'approach', 'place', 'put', 'move', "
        "'push' or 'define'",
    ),
    (
        "place recycle-bin at",
        1,
        21,
        "expected a place after 'at', such as 'center' or '(3, 2)'",
    ),
    (
        "place recycle-bin at $",
        1,
        22,
        "unexpected character '$'; expected a place after 'at', such as 'center' or '(3, 2)'",
    ),
    (
        "face",
        1,
        5,
        "expected an object after 'face', such as 'recycle-bin', 'tracker 7' or 'concept 3'",
    ),
    ("place bin", 1, 10, "expected 'at', 'to' or 'in' and a place after 'bin'"),
    ("face trakcer 7", 1, 14, "unknown word 'trakcer'; did you mean 'tracker'?"),
    ("place bin ta center", 1, 11, "unknown word 'ta'; did you mean 'at' or 'to'?"),
    (
        "face bin\nplace bin at center withn 0.5",
        2,
        21,
        "unknown word 'withn'; did you mean 'within'?",
    ),
    (
        "place recycle bin at center",
        1,
        15,
        "names of several words are joined by hyphens, such as 'recycle-bin', not 'recycle bin'",
    ),
    ("place bin at center 0.5", 1, 21, "expected 'within' before the distance, as in 'within 0.5'"),
    ("approach bin within", 1, 20, "expected a distance after 'within', such as '0.5' or '50 cm'"),
    (
        "approach bin within 5 feet",
        1,
        23,
        "expected a unit ('m', 'cm' or 'mm') or 'then', ';' or the end of the line, got 'feet'",
    ),
    ("face bin within 5", 1, 10, "'face' takes no distance: it means angle within 10 of 90"),
    ("face tracker", 1, 13, "expected a number after 'tracker', such as 'tracker 7'"),
    (
        "face tracker 7.5",
        1,
        15,
        "a tracker or concept is named by a whole number, such as 'tracker 7'",
    ),
    (
        "define place dock at center",
        1,
        22,
        "a place is defined at a point, such as 'define place dock at (1.5, 2)'",
    ),
    (
        "define dock at (1, 2)",
        1,
        8,
        "expected 'place' after 'define', as in 'define place dock at (1.5, 2)'",
    ),
    (
        "place bin at (3 2)",
        1,
        17,
        "expected ',' between the coordinates of a point, such as '(3, 2)'",
    ),
    ("place bin at (3, 2", 1, 19, "expected ')' to close the point, such as '(3, 2)'"),
    ("then face bin", 1, 1, "'then' joins the goals of one sentence; it cannot begin one"),
    ("face a;\n  then face b", 2, 3, "'then' joins the goals of one sentence; it cannot begin one"),
    (
        "face bin then  # more to come",
        1,
        14,
        "expected a goal: 'face', 'approach', 'place', 'put', 'move' or 'push' after 'then'",
    ),
    ("face bin bin", 1, 10, "expected 'then', ';' or the end of the line after 'bin'"),
    ("place bin at center of the", 1, 27, "expected 'room' after 'the'"),
    # The verb decides: 'face box' shares its LALR state with 'place box', which takes a place.
    ("face box at center", 1, 10, "'face' takes an object only, such as 'face recycle-bin'"),
    ("face the tracker 7 to (1, 2)", 1, 20, FACE_ONLY),
    ("approach box in dock", 1, 14, APPROACH_ONLY),
    ("approach box within 5 at dock", 1, 23, APPROACH_ONLY),
    ("face a then approach b at c", 1, 24, APPROACH_ONLY),
    (
        "face box $",
        1,
        10,
        "unexpected character '$'; expected 'then', ';' or the end of the line after 'box'",
    ),
    (
        "face a;\nface box %",
        2,
        10,
        "unexpected character '%'; expected 'then', ';' or the end of the line after 'box'",
    ),
    (
        "approach box $",
        1,
        14,
        "unexpected character '$'; expected 'within' and a distance, or 'then', ';' or the end of "
        "the line after 'box'",
    ),
    (
        "place box $",
        1,
        11,
        "unexpected character '$'; expected 'at', 'to' or 'in' and a place after 'box'",
    ),
    (
        "define place dock at (1, 2) $",
        1,
        29,
        "unexpected character '$'; expected ';' or the end of the line after ')'",
    ),
    (
        "define place dock at (1, 2) then face x",
        1,
        29,
        "expected ';' or the end of the line after ')'",
    ),
]


@pytest.mark.parametrize(("text", "line", "column", "message"), SYNTAX_ERRORS)
def test_syntax_errors_say_what_was_expected_where(
    text: str, line: int, column: int, message: str
) -> None:
    with pytest.raises(GoalSyntaxError) as caught:
        parse(text)
    error = caught.value
    assert (error.message, error.line, error.column) == (message, line, column)
    assert str(error).startswith(f"line {line}, column {column}: {message}\n")


def test_a_syntax_error_shows_its_line_with_a_caret() -> None:
    with pytest.raises(GoalSyntaxError) as caught:
        parse("face bin\n\tplace recycle-bin at\nface x")
    assert caught.value.context == "\tplace recycle-bin at\n\t                    ^"
    assert isinstance(caught.value, SyntaxError)


@pytest.mark.parametrize(
    "text", ["approach the the", "face the THE", "define place the at (1, 2)", "face the tracker"]
)
def test_the_tracker_and_concept_are_never_a_name(text: str) -> None:
    # Found by test_properties: 'approach the the' parsed as a label 'the' and printed back as
    # 'approach the', which does not parse.
    with pytest.raises(GoalSyntaxError):
        parse(text)


def test_names_that_start_with_a_reserved_word_are_names() -> None:
    assert str(parse("face the-bin")) == "face the-bin"
    assert str(parse("place theory at tracker-dock")) == "place theory at tracker-dock"
