"""Properties of the goal language: any text parses or is a GoalSyntaxError; print -> parse is the identity."""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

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
    format_script,
    parse,
)
from dsl.ast import KEYWORDS, PREPS, VERBS
from kb.errors import GoalSyntaxError

names = st.from_regex(r"\A[A-Za-z_][A-Za-z0-9_]{0,6}(-[A-Za-z0-9_]{1,3}){0,2}\Z").filter(
    lambda n: n.lower() not in KEYWORDS
)
numbers = st.floats(allow_nan=False) | st.integers(-(10**6), 10**6).map(float)
ids = st.integers(0, 10**12)
objects = st.one_of(names.map(LabelRef), ids.map(TrackerRef), ids.map(ConceptRef))
points = st.builds(Point, numbers | names, numbers | names)
places = st.one_of(st.just(Center()), names.map(NamedPlace), points)
distances = st.builds(Distance, numbers, st.sampled_from([None, "m", "cm", "mm"]))
goals = st.one_of(
    st.builds(Face, objects),
    st.builds(Approach, objects, st.none() | distances),
    st.builds(
        Place,
        st.sampled_from(VERBS),
        objects,
        st.sampled_from(PREPS),
        places,
        st.none() | distances,
    ),
)
statements = st.one_of(
    goals,
    st.lists(goals, min_size=2, max_size=4).map(lambda steps: Sequence(tuple(steps))),
    st.builds(Define, names, points),
)
scripts = st.lists(statements, max_size=6).map(lambda s: Script(tuple(s)))


@settings(max_examples=300, deadline=None)
@given(scripts)
def test_printing_and_parsing_a_tree_gives_it_back(script: Script) -> None:
    assert parse(format_script(script)) == script
    assert str(script) == format_script(script)


# Texts near the language: its own words, names, numbers and punctuation in any order, so most
# parser states and every error path are reached (plain random text mostly fails at once).
VOCABULARY = sorted(KEYWORDS) + ["recycle-bin", "dock", "x", "7", "0.5", "-2", "1e3", "(", ")", ","]
near_texts = st.lists(
    st.sampled_from(VOCABULARY) | st.sampled_from([";", "\n", "# note\n", "\t", "$", "@", "("]),
    max_size=14,
).map(" ".join)


def _parses_or_syntax_error(text: str) -> None:
    try:
        script = parse(text)
    except GoalSyntaxError as error:
        assert error.line >= 1 and error.column >= 1
        assert error.message and "^" in error.context
    else:
        assert parse(format_script(script)) == script  # what parses also prints back


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(near_texts)
def test_any_text_of_the_languages_words_parses_or_is_a_syntax_error(text: str) -> None:
    _parses_or_syntax_error(text)


@settings(max_examples=300, deadline=None)
@given(st.text(max_size=40))
def test_any_text_at_all_parses_or_is_a_syntax_error(text: str) -> None:
    _parses_or_syntax_error(text)


@settings(max_examples=200, deadline=None)
@given(scripts, st.integers(0, 200), st.text(max_size=3))
def test_a_damaged_script_parses_or_is_a_syntax_error(script: Script, at: int, junk: str) -> None:
    text = format_script(script)
    at = min(at, len(text))
    _parses_or_syntax_error(text[:at] + junk + text[at + len(junk) :])
