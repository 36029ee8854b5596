"""Parse goal sentences into the syntax tree, with syntax errors a person can act on.

``parse(text) -> Script`` uses the LALR grammar ``goals.lark`` (contextual lexer, positions kept).
A syntax error becomes a ``GoalSyntaxError`` with the line, the column, the line with a caret, and
what was expected in the language's own words; typical mistakes are recognised with lark's
``match_examples`` (its algorithm) and typo'd keywords get a "did you mean" from ``difflib``.
"""

from __future__ import annotations

import difflib
import re
from copy import copy
from functools import cache
from importlib import resources

from lark import Lark, Token, Transformer, Tree, UnexpectedInput, v_args
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedToken
from lark.tree import Meta

from dsl.ast import (
    KEYWORDS,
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
)
from kb.errors import GoalSyntaxError

__all__ = ["COMMANDS", "grammar", "parse"]

_UNIT_OF = {
    "m": "m",
    "metre": "m",
    "metres": "m",
    "meter": "m",
    "meters": "m",
    "cm": "cm",
    "mm": "mm",
}


@cache
def grammar() -> Lark:
    """The goal language's LALR parser (built once)."""
    text = resources.files("dsl").joinpath("goals.lark").read_text(encoding="utf-8")
    return Lark(
        text,
        parser="lalr",
        lexer="contextual",
        propagate_positions=True,
        maybe_placeholders=True,
    )


def _at(meta: Meta) -> dict[str, int]:
    if getattr(meta, "empty", True):
        return {"line": 0, "column": 0}
    return {"line": meta.line, "column": meta.column}


@v_args(meta=True)
class _ToAst(Transformer):
    """Lark tree -> dataclass nodes; each method is named after its rule."""

    def start(self, meta: Meta, children: list[object]) -> Script:
        return Script(tuple(c for c in children if c is not None))  # type: ignore[misc]

    def sequence(self, meta: Meta, children: list[object]) -> Sequence:
        return Sequence(tuple(children), **_at(meta))  # type: ignore[arg-type]

    def face(self, meta: Meta, children: list[object]) -> Face:
        return Face(children[1], **_at(meta))  # type: ignore[arg-type]

    def approach(self, meta: Meta, children: list[object]) -> Approach:
        return Approach(children[1], children[2], **_at(meta))  # type: ignore[arg-type]

    def place(self, meta: Meta, children: list[object]) -> Place:
        verb, obj, prep, where, within = children
        return Place(verb, obj, prep, where, within, **_at(meta))  # type: ignore[arg-type]

    def verb(self, meta: Meta, children: list[Token]) -> str:
        return str(children[0]).lower()

    prep = verb

    def define(self, meta: Meta, children: list[object]) -> Define:
        return Define(str(children[2]), children[4], **_at(meta))  # type: ignore[arg-type]

    def label(self, meta: Meta, children: list[object]) -> LabelRef:
        return LabelRef(str(children[-1]), **_at(meta))

    def tracker(self, meta: Meta, children: list[object]) -> TrackerRef:
        return TrackerRef(int(str(children[-1])), **_at(meta))

    def concept(self, meta: Meta, children: list[object]) -> ConceptRef:
        return ConceptRef(int(str(children[-1])), **_at(meta))

    def center(self, meta: Meta, children: list[object]) -> Center:
        return Center(**_at(meta))

    def named(self, meta: Meta, children: list[object]) -> NamedPlace:
        return NamedPlace(str(children[-1]), **_at(meta))

    def point(self, meta: Meta, children: list[object]) -> Point:
        x, y = children[1], children[3]
        assert isinstance(x, Token) and isinstance(y, Token)
        return Point(
            _coordinate(x),
            _coordinate(y),
            coordinates_at=((x.line or 0, x.column or 0), (y.line or 0, y.column or 0)),
            **_at(meta),
        )

    def distance(self, meta: Meta, children: list[object]) -> Distance:
        number, unit = children
        assert isinstance(number, Token)
        return Distance(float(number), unit, **_at(meta))  # type: ignore[arg-type]

    def unit(self, meta: Meta, children: list[Token]) -> str:
        return _UNIT_OF[str(children[0]).lower()]


def _coordinate(token: Token) -> float | str:
    return float(token) if token.type == "NUMBER" else str(token)


def parse(text: str) -> Script:
    """Parse goal sentences.

    Args:
        text: the sentences, one a line or separated by ``;``; ``then`` joins steps.

    Returns:
        The script; every node keeps its line and column, ``source`` keeps ``text``.

    Raises:
        GoalSyntaxError: the text does not follow the grammar (never any other error).

    >>> parse("place the recycle-bin at center").statements[0].object.name
    'recycle-bin'
    """
    try:
        tree = grammar().parse(text)
    except UnexpectedInput as error:
        raise _syntax_error(text, error) from None
    script = _ToAst().transform(tree)
    return Script(script.statements, line=1, column=1, source=text)


# --- Syntax errors in the language's own words ------------------------------------------------

COMMANDS = ("face", "approach", "place", "put", "move", "push", "define")

_OBJECT = "an object, such as 'recycle-bin', 'tracker 7' or 'concept 3'"
_PLACE = "a place, such as 'center' or '(3, 2)'"
_DISTANCE = "a distance, such as '0.5' or '50 cm'"
_END = "'then', ';' or the end of the line"

# Typical mistakes, matched by parser state as lark's match_examples does; the message is formatted
# with {prev} (the word before the error) and {got} (the word at it).
_EXAMPLES: dict[str, list[str]] = {
    "expected 'within' before the distance, as in 'within {got}'": [
        "place bin at center 0.5",
        "approach bin 1",
        "place bin at dock 2",
        "place bin at the center of the room 0.3",
    ],
    "expected a number after '{prev}', such as 'tracker 7'": ["face tracker x", "face tracker"],
    "expected a number after '{prev}', such as 'concept 3'": ["face concept x", "face concept"],
    "a tracker or concept is named by a whole number, such as 'tracker 7'": ["face tracker 7.5"],
    "a place is defined at a point, such as 'define place dock at (1.5, 2)'": [
        "define place dock at center",
        "define place dock at dock",
    ],
    "expected a name after 'define place', such as 'define place dock at (1.5, 2)'": [
        "define place at (1, 2)",
        "define place (1, 2)",
        "define place",
    ],
    "expected 'place' after 'define', as in 'define place dock at (1.5, 2)'": [
        "define dock at (1, 2)",
        "define",
    ],
    "expected 'at' and a point after the place's name, as in 'define place dock at (1.5, 2)'": [
        "define place dock (1, 2)",
        "define place dock",
    ],
    "expected ',' between the coordinates of a point, such as '(3, 2)'": [
        "place bin at (3 2)",
        "place bin at (3",
    ],
    "expected ')' to close the point, such as '(3, 2)'": [
        "place bin at (3, 2",
        "place bin at (3, 2 then",
        "place bin at (3, 2, 1)",
    ],
    "expected a number for the coordinate, such as '(3, 2)'": [
        "place bin at (",
        "place bin at (3,",
        "place bin at ()",
        "place bin at (3, )",
    ],
    "'face' takes no distance: it means angle within 10 of 90": ["face bin within 5"],
    "expected a unit ('m', 'cm' or 'mm') or " + _END + ", got '{got}'": [
        "approach bin within 5 feet",
        "approach bin within 5 inches",
    ],
}


@cache
def _example_errors() -> tuple[tuple[str, UnexpectedInput], ...]:
    """Each typical mistake's message with the error lark raises for it (parsed once)."""
    errors = []
    for message, texts in _EXAMPLES.items():
        for text in texts:
            try:
                grammar().parse(text)
            except UnexpectedInput as error:
                errors.append((message, error))
            else:  # pragma: no cover - an example that parses is a mistake in this table
                raise AssertionError(f"the mistake example {text!r} parses")
    return tuple(errors)


def _match_examples(error: UnexpectedInput) -> str | None:
    """lark's ``UnexpectedInput.match_examples`` with ``use_accepts=True``, over cached errors.

    Written out because lark 1.3.1's own formats a debug line with ``%d`` of a ``ParserState``
    and raises TypeError when two examples share a state but not their accepted tokens.
    """
    candidate = None
    accepts = getattr(error, "accepts", None)
    for message, example in _example_errors():
        if example.state != error.state:
            continue
        both_tokens = isinstance(error, UnexpectedToken) and isinstance(example, UnexpectedToken)
        if both_tokens and example.accepts != accepts:
            continue
        tokens = (UnexpectedToken, UnexpectedEOF)
        if (
            isinstance(error, tokens)
            and isinstance(example, tokens)
            and example.token == error.token
        ):
            return message  # the very same word in the same state: the best match
        if candidate is None:
            candidate = message
    return candidate


_WORD = re.compile(r"[A-Za-z_][\w-]*|[+-]?[0-9.]+(?:[eE][+-]?[0-9]+)?|\S")


def _syntax_error(text: str, error: UnexpectedInput) -> GoalSyntaxError:
    line, column, pos = _where(text, error)
    context = _context(text, line, column)
    got = _got(text, error, pos)
    before = text[:pos].rsplit("\n", 1)[-1]
    before_words = _WORD.findall(before.split("#", 1)[0])
    prev = before_words[-1] if before_words else ""
    try:
        expected = _expected(error)
        message = _message(text, error, got, prev, expected)
    except Exception:  # the error message must never itself fail: fall back to the plain form
        message = _generic(
            got, prev, _lark_expected(error), isinstance(error, UnexpectedCharacters)
        )
    return GoalSyntaxError(message, line=line, column=column, context=context)


def _where(text: str, error: UnexpectedInput) -> tuple[int, int, int]:
    """1-based line and column of the error, and its offset; a 'then' token points at 'then'."""
    if isinstance(error, UnexpectedEOF) or (
        isinstance(error, UnexpectedToken) and error.token.type == "$END"
    ):
        pos = len(text.rstrip())
        pos = _strip_comment_end(text, pos)
    else:
        pos = error.pos_in_stream if error.pos_in_stream is not None else 0
        if isinstance(error, UnexpectedToken) and error.token.type == "_THEN":
            pos += len(error.token) - 4
    line = text.count("\n", 0, pos) + 1
    column = pos - (text.rfind("\n", 0, pos) + 1) + 1
    return line, column, pos


def _strip_comment_end(text: str, pos: int) -> int:
    """The end of the last line's words when the text ends: after its code, before a comment."""
    start = text.rfind("\n", 0, pos) + 1
    code = text[start:pos].split("#", 1)[0].rstrip()
    if not code and start > 0:
        return _strip_comment_end(text, start - 1)
    return start + len(code)


def _context(text: str, line: int, column: int) -> str:
    lines = text.split("\n")
    shown = lines[line - 1] if 0 < line <= len(lines) else ""
    shown = shown.rstrip("\r")
    caret = "".join(c if c == "\t" else " " for c in shown[: column - 1])
    return f"{shown}\n{caret}^"


def _got(text: str, error: UnexpectedInput, pos: int) -> str:
    if isinstance(error, UnexpectedToken):
        if error.token.type == "$END":
            return ""
        if error.token.type == "_THEN":
            return "then"
        return str(error.token)
    if isinstance(error, UnexpectedCharacters):
        match = _WORD.match(text, pos)
        return match.group(0) if match else text[pos : pos + 1]
    return ""


def _expected(error: UnexpectedInput) -> set[str]:
    """The terminals that could come next, as the parser state says (not the lexer's guess)."""
    if isinstance(error, UnexpectedCharacters) and error.state is not None:
        # The contextual lexer allows what the merged LALR state might take ('face box' shares its
        # state with 'place box', so 'at' would be allowed); only feeding each terminal to the
        # parser tells what this sentence can take next.
        return _accepts(error.state) - {"WS", "COMMENT"}
    return _lark_expected(error)


def _accepts(state: object) -> set[str]:
    """The terminals the parser ``state`` would shift (after its reductions), as lark's ``accepts``."""
    conf = copy(state.parse_conf)  # type: ignore[attr-defined]
    conf.callbacks = {}  # no tree building while trying
    accepted = set()
    for name in conf.parse_table.states[state.position]:  # type: ignore[attr-defined]
        if not name.isupper():
            continue
        trial = state.copy(deepcopy_values=False)  # type: ignore[attr-defined]
        trial.parse_conf = conf
        try:
            trial.feed_token(Token(name, ""), is_end=name == "$END")
        except UnexpectedInput:
            continue
        accepted.add(name)
    return accepted


def _goal_verb(error: UnexpectedInput) -> str | None:
    """The command that begins the goal the error is in ('face', 'place', 'define', ...), if any.

    The goal starts after the last ';', line break or 'then' on the parser's value stack, and its
    first value is the command's token (or the ``verb`` rule's tree for place/put/move/push).
    """
    state = getattr(error, "state", None)
    stack = getattr(state, "value_stack", None)
    if not stack:
        return None
    start = 0
    for i in range(len(stack) - 1, -1, -1):
        value = stack[i]
        if isinstance(value, Token) and value.type in ("_SEP", "_THEN"):
            start = i + 1
            break
    if start >= len(stack):
        return None
    head = stack[start]
    if isinstance(head, Tree) and head.data == "verb" and head.children:
        head = head.children[0]
    if isinstance(head, Token) and str(head).lower() in COMMANDS:
        return str(head).lower()
    return None


def _lark_expected(error: UnexpectedInput) -> set[str]:
    if isinstance(error, UnexpectedToken):
        names = set(error.accepts or error.expected)
    elif isinstance(error, UnexpectedCharacters):
        names = set(error.allowed or ())
    elif isinstance(error, UnexpectedEOF):
        names = set(error.expected)
    else:
        names = set()
    return names - {"WS", "COMMENT"}


_KEYWORD_OF = {
    "FACE": "face",
    "APPROACH": "approach",
    "PLACE": "place",
    "PUT": "put",
    "MOVE": "move",
    "PUSH": "push",
    "DEFINE": "define",
    "AT": "at",
    "TO": "to",
    "IN": "in",
    "_WITHIN": "within",
    "THE": "the",
    "TRACKER": "tracker",
    "CONCEPT": "concept",
    "CENTER": "center",
    "CENTRE": "centre",
    "OF": "of",
    "ROOM": "room",
    "_THEN": "then",
    "M": "m",
    "CM": "cm",
    "MM": "mm",
}


def _message(text: str, error: UnexpectedInput, got: str, prev: str, expected: set[str]) -> str:
    is_word = bool(re.fullmatch(r"[A-Za-z_][\w-]*", got))
    word = got.lower()
    if "FACE" in expected:
        commands = COMMANDS if "DEFINE" in expected else COMMANDS[:-1]
        if word == "then":
            return "'then' joins the goals of one sentence; it cannot begin one"
        if is_word:
            close = difflib.get_close_matches(word, commands, n=1, cutoff=0.6)
            if close:
                return f"unknown command '{got}'; did you mean '{close[0]}'?"
            return f"unknown command '{got}'; a goal begins with {_quoted(commands)}"
    if is_word and word not in KEYWORDS:  # a keyword in the wrong place is no typo
        close = _close_keywords(word, {_KEYWORD_OF[n] for n in expected if n in _KEYWORD_OF})
        if close:
            return f"unknown word '{got}'; did you mean {_quoted(close)}?"
    if re.fullmatch(r"[0-9]+", got) and prev.lower() not in KEYWORDS:
        close = _close_keywords(prev.lower(), {"tracker", "concept"})
        if close:  # 'face trakcer 7' read 'trakcer' as a label, then met the number
            return f"unknown word '{prev}'; did you mean {_quoted(close)}?"
    if {"AT", "TO", "IN"} <= expected and is_word and word not in KEYWORDS and prev:
        after = _WORD.findall(text[error.pos_in_stream + len(got) :].split("\n", 1)[0])
        if after and after[0].lower() in ("at", "to", "in"):
            return (
                "names of several words are joined by hyphens, "
                f"such as '{prev}-{got}', not '{prev} {got}'"
            )
    verb = _goal_verb(error)
    is_token = isinstance(error, UnexpectedToken)
    if is_token and verb in _TAKES and error.token.type in ("AT", "TO", "IN"):
        # Without this, 'face box at center' would match the state of 'face bin within 5'.
        return _TAKES[verb]
    if isinstance(error, UnexpectedToken | UnexpectedEOF) and error.state is not None:
        label = _match_examples(error)
        if label is not None:
            return label.format(prev=prev, got=got)
    return _generic(got, prev, expected, isinstance(error, UnexpectedCharacters))


# What a goal that takes no place takes, said when it is given one ('face box at center').
_TAKES = {
    "face": "'face' takes an object only, such as 'face recycle-bin'",
    "approach": (
        "'approach' takes an object and a distance only, such as "
        "'approach recycle-bin within 50 cm'"
    ),
}


def _close_keywords(word: str, keywords: set[str]) -> list[str]:
    """The keywords a typo'd word most likely meant (ties kept); short words match their own length."""
    scored = []
    for keyword in sorted(keywords):
        short = min(len(word), len(keyword)) < 3
        if keyword == word or (short and len(word) != len(keyword)):
            continue
        ratio = difflib.SequenceMatcher(None, word, keyword).ratio()
        if ratio >= (0.5 if short else 0.6):
            scored.append((ratio, keyword))
    best = max((r for r, _ in scored), default=0.0)
    return [k for r, k in scored if r == best]


def _quoted(words: tuple[str, ...] | list[str]) -> str:
    quoted = [f"'{w}'" for w in words]
    return quoted[0] if len(quoted) == 1 else ", ".join(quoted[:-1]) + " or " + quoted[-1]


def _generic(got: str, prev: str, expected: set[str], stray: bool = False) -> str:
    """'expected <what> after '<prev>'' in the language's words, from the acceptable terminals."""
    if "DEFINE" in expected:
        what = "a command: " + _quoted(COMMANDS)
    elif "FACE" in expected:
        what = "a goal: " + _quoted(COMMANDS[:-1])
    elif "TRACKER" in expected:
        what = _OBJECT
    elif "CENTER" in expected:
        what = _PLACE
    elif {"AT", "TO", "IN"} <= expected:
        what = "'at', 'to' or 'in' and a place"
    elif "AT" in expected:
        what = "'at' and a point"
    elif "PLACE" in expected:
        what = "'place'"
    elif "M" in expected:
        what = "a unit ('m', 'cm' or 'mm') or " + _END
    elif "_WITHIN" in expected:
        what = "'within' and a distance, or " + _END
    elif "_THEN" in expected:
        what = _END
    elif "$END" in expected or "_SEP" in expected:  # after a 'define', which 'then' cannot follow
        what = "';' or the end of the line"
    elif "NUMBER" in expected and "NAME" in expected:
        what = "a number for the coordinate"
    elif "NUMBER" in expected:
        what = _DISTANCE
    elif "INT" in expected:
        what = "a whole number"
    elif {"COMMA", "RPAR"} <= expected:
        what = "',' or ')'"
    elif "COMMA" in expected:
        what = "','"
    elif "RPAR" in expected:
        what = "')'"
    elif "ROOM" in expected:
        what = "'room'"
    elif "THE" in expected:
        what = "'the room'"
    elif "NAME" in expected:
        what = "a name"
    else:
        what = " or ".join(sorted(expected)) or "nothing more"
    after = f" after '{prev}'" if prev else ""
    if what.startswith(("a place", "an object", "a distance")):
        head, _, example = what.partition(", such as ")
        message = f"expected {head}{after}" + (f", such as {example}" if example else "")
    else:
        message = f"expected {what}{after}"
    if stray:
        message = f"unexpected character '{got}'; {message}"
    return message
