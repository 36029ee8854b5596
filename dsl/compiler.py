"""Compile goal sentences to the percept goals the planner fulfils, checking names and values.

``face X`` -> angle(tau_X) within 10 of 90 (the paper's facing task); ``approach X [within D]`` ->
dist(tau_X) <= D (default 1.0 m); ``place X at P [within D]`` -> ||loc(tau_X) - P|| <= D (default
0.15 m). Subjects stay symbolic (label, tracker id, concept id as written); places become points.

How ``then`` maps: ``compile`` returns every goal of the script in the order written, so a
sentence ``a then b`` gives [a, b] and the planner achieves them one after the other, as it does
the sentences. ``compile_sentences`` keeps the structure: one tuple per sentence (per ``;`` or
line), its ``then`` steps in order, for a planner that abandons the rest of a sentence when a step
fails. ``define`` statements produce no goal.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Protocol

from dsl.ast import (
    Approach,
    Center,
    ConceptRef,
    Define,
    Distance,
    Face,
    Goal,
    LabelRef,
    NamedPlace,
    Node,
    ObjectRef,
    Place,
    PlaceRef,
    Point,
    Script,
    Sequence,
    TrackerRef,
    format_number,
)
from dsl.parser import parse
from kb.errors import GoalError, GoalNameError, RoomError
from kb.ontology import Concept, Label, PerceptGoal
from kb.ontology import Place as PlaceRecord
from kb.ontology import Point as XY

__all__ = [
    "APPROACH_DISTANCE",
    "DEFAULT_ROOM",
    "FACING_ANGLE",
    "FACING_TOLERANCE",
    "PLACE_TOLERANCE",
    "Names",
    "compile",
    "compile_goals",
    "compile_sentences",
]

FACING_ANGLE = 90.0
"""The percept angle of straight ahead (a bearing in degrees; the beam index on the default
laser): the paper's facing goal is |angle - 90| < 10."""
FACING_TOLERANCE = 10.0
APPROACH_DISTANCE = 1.0
"""m: ``approach X`` without ``within``."""
PLACE_TOLERANCE = 0.15
"""m: ``place X at P`` without ``within`` (the paper's)."""
DEFAULT_ROOM = (0.0, 0.0, 6.0, 4.0)
"""(xmin, ymin, xmax, ymax) of the default 6 m x 4 m room, m; its centre is (3, 2)."""


class _KnowsNames(Protocol):
    """The part of ``kb.store.KnowledgeBase`` that names come from (dsl does not import the store)."""

    def labels(self) -> Iterable[Label]: ...
    def places(self) -> Iterable[PlaceRecord]: ...
    def concepts(self) -> Iterable[Concept]: ...


def _room(room: Iterable[float]) -> tuple[float, float, float, float]:
    values = tuple(float(v) for v in room)
    if len(values) == 2:
        values = (0.0, 0.0, *values)
    if len(values) != 4:
        raise RoomError(
            f"room must be (width, height) or (xmin, ymin, xmax, ymax), actual value: {values}"
        )
    xmin, ymin, xmax, ymax = values
    if not (xmin < xmax and ymin < ymax) or not all(math.isfinite(v) for v in values):
        raise RoomError(f"room must have a positive, finite extent, actual value: {values}")
    return (xmin, ymin, xmax, ymax)


@dataclass(frozen=True)
class Names:
    """What the knowledge base knows, to check a script's references against.

    Args:
        labels: the concepts' labels.
        places: named points of the room frame, m.
        room: (xmin, ymin, xmax, ymax) or (width, height) from (0, 0), m; points must lie in it.
        center: where ``center`` is (the free-space centre of the stored map); None: the place named
            "center" if any, else the room's centre.
        concepts: the known concept ids; None: concept ids are not checked.
    """

    labels: frozenset[str] = frozenset()
    places: Mapping[str, XY] = field(default_factory=dict)
    room: tuple[float, ...] = DEFAULT_ROOM
    center: XY | None = None
    concepts: frozenset[int] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "labels", frozenset(self.labels))
        object.__setattr__(
            self, "places", {k: (float(x), float(y)) for k, (x, y) in self.places.items()}
        )
        object.__setattr__(self, "room", _room(self.room))
        if self.concepts is not None:
            object.__setattr__(self, "concepts", frozenset(self.concepts))

    @classmethod
    def from_records(
        cls,
        labels: Iterable[Label],
        places: Iterable[PlaceRecord],
        *,
        room: tuple[float, ...] = DEFAULT_ROOM,
    ) -> Names:
        """Names from the knowledge base's records; a place named "center" is the room's centre."""
        by_name = {p.name: p.point for p in places}
        return cls(
            labels=frozenset(label.name for label in labels),
            places=by_name,
            room=room,
            center=by_name.get("center"),
        )

    @classmethod
    def from_knowledge_base(
        cls, kb: _KnowsNames, *, room: tuple[float, ...] = DEFAULT_ROOM
    ) -> Names:
        """What an open ``kb.store.KnowledgeBase`` knows: its labels, places and concept ids."""
        names = cls.from_records(kb.labels(), kb.places(), room=room)
        object.__setattr__(
            names, "concepts", frozenset(c.id for c in kb.concepts() if c.id is not None)
        )
        return names

    @property
    def room_center(self) -> XY:
        if self.center is not None:
            return self.center
        if "center" in self.places:
            return self.places["center"]
        xmin, ymin, xmax, ymax = self.room  # type: ignore[misc]
        return ((xmin + xmax) / 2.0, (ymin + ymax) / 2.0)


def compile_sentences(
    script: Script | str, names: Names | None = None
) -> list[tuple[PerceptGoal, ...]]:
    """Compile a script to one tuple of goals per sentence, its ``then`` steps in order.

    Args:
        script: a parsed script, or text to parse.
        names: what the knowledge base knows; None: labels and concepts are not checked, and the
            room is the default one.

    Raises:
        GoalSyntaxError: ``script`` is text that does not parse.
        GoalNameError: an unknown label, place or concept (an ``UnknownNameError``).
        GoalError: a zero or negative distance, a coordinate that is no number, a point outside
            the room, a place defined twice.
    """
    if isinstance(script, str):
        script = parse(script)
    return _Compiler(script, names).run()


def compile_goals(script: Script | str, names: Names | None = None) -> list[PerceptGoal]:
    """Compile a script to its percept goals, in the order written (``a then b`` gives [a, b]).

    See ``compile_sentences`` for arguments and errors.

    >>> [str(g) for g in compile_goals("place recycle-bin at center")]
    ['loc(tau_recycle-bin) within 0.15 of (3, 2)']
    """
    return [goal for sentence in compile_sentences(script, names) for goal in sentence]


compile = compile_goals  # the name for it (shadows the builtin inside dsl only)


class _Compiler:
    def __init__(self, script: Script, names: Names | None) -> None:
        self.script = script
        self.names = names
        self.room = names.room if names is not None else DEFAULT_ROOM
        self.lines = script.source.split("\n") if script.source else []
        self.defined: dict[str, tuple[XY, Define]] = {}

    def run(self) -> list[tuple[PerceptGoal, ...]]:
        later = {s.name: s for s in self.script.statements if isinstance(s, Define)}
        self.later = later
        sentences: list[tuple[PerceptGoal, ...]] = []
        for statement in self.script.statements:
            if isinstance(statement, Define):
                self.define(statement)
            elif isinstance(statement, Sequence):
                sentences.append(tuple(self.goal(step) for step in statement.steps))
            else:
                sentences.append((self.goal(statement),))
        return sentences

    # --- errors at a node's position ---

    def context(self, line: int, column: int) -> str:
        if not 0 < line <= len(self.lines):
            return ""
        shown = self.lines[line - 1].rstrip("\r")
        return shown + "\n" + "".join(c if c == "\t" else " " for c in shown[: column - 1]) + "^"

    def error(self, message: str, at: Node | tuple[int, int]) -> GoalError:
        line, column = at.where if isinstance(at, Node) else at
        return GoalError(message, line=line, column=column, context=self.context(line, column))

    def unknown(self, message: str, name: str, known: Iterable[str], at: Node) -> GoalNameError:
        known = sorted(set(known))
        close = tuple(difflib.get_close_matches(name, known, n=3, cutoff=0.6))
        if close:
            message += "; did you mean " + " or ".join(f"'{c}'" for c in close) + "?"
        elif not known:
            message += "; none are known yet"
        else:
            shown = ", ".join(f"'{k}'" for k in known[:8]) + (", ..." if len(known) > 8 else "")
            message += f"; the known ones are {shown}"
        return GoalNameError(
            message,
            line=at.line,
            column=at.column,
            context=self.context(at.line, at.column),
            name=name,
            suggestions=close,
        )

    # --- statements ---

    def define(self, statement: Define) -> None:
        if statement.name in self.defined:
            first = self.defined[statement.name][1]
            raise self.error(
                f"place '{statement.name}' is already defined, at line {first.line}", statement
            )
        self.defined[statement.name] = (self.point(statement.point), statement)

    def goal(self, goal: Goal) -> PerceptGoal:
        subject, kind = self.subject(goal.object)
        if isinstance(goal, Face):
            return PerceptGoal(subject, kind, "angle", "within", FACING_ANGLE, FACING_TOLERANCE)
        if isinstance(goal, Approach):
            distance = self.distance(goal.within, APPROACH_DISTANCE)
            return PerceptGoal(subject, kind, "dist", "<=", distance, 0.0)
        assert isinstance(goal, Place)
        target = self.place(goal.place)
        tolerance = self.distance(goal.within, PLACE_TOLERANCE)
        return PerceptGoal(subject, kind, "loc", "within", target, tolerance)

    def subject(self, ref: ObjectRef) -> tuple[str | int, str]:
        if isinstance(ref, TrackerRef):
            return ref.id, "tracker"  # trackers live at run time: the planner checks them
        if isinstance(ref, ConceptRef):
            known = self.names.concepts if self.names is not None else None
            if known is not None and ref.id not in known:
                raise self.unknown(
                    f"no concept has the id {ref.id}", str(ref.id), map(str, known), ref
                )
            return ref.id, "concept"
        assert isinstance(ref, LabelRef)
        if self.names is not None and ref.name not in self.names.labels:
            raise self.unknown(
                f"no concept is labelled '{ref.name}'", ref.name, self.names.labels, ref
            )
        return ref.name, "label"

    def place(self, ref: PlaceRef) -> XY:
        if isinstance(ref, Point):
            return self.point(ref)
        if isinstance(ref, Center):
            if "center" in self.defined:
                return self.defined["center"][0]
            return self.names.room_center if self.names is not None else _center(self.room)
        assert isinstance(ref, NamedPlace)
        if ref.name in self.defined:
            return self.defined[ref.name][0]
        if self.names is not None and ref.name in self.names.places:
            return self.names.places[ref.name]
        if ref.name in self.later:
            raise self.error(
                f"place '{ref.name}' is used before it is defined, at line "
                f"{self.later[ref.name].line}",
                ref,
            )
        known = {"center", *self.defined, *(self.names.places if self.names else ())}
        raise self.unknown(f"no place is named '{ref.name}'", ref.name, known, ref)

    def point(self, point: Point) -> XY:
        xy = []
        for i, value in enumerate((point.x, point.y)):
            at = point.coordinates_at[i] if len(point.coordinates_at) > i else point.where
            if isinstance(value, str):
                raise self.error(f"a coordinate must be a number, actual value: '{value}'", at)
            if not math.isfinite(value):
                raise self.error(
                    f"a coordinate must be finite, actual value: {format_number(value)}", at
                )
            xy.append(float(value))
        x, y = xy
        xmin, ymin, xmax, ymax = self.room
        if not (xmin <= x <= xmax and ymin <= y <= ymax):
            raise self.error(
                f"point {point} is outside the room, which spans x in [{format_number(xmin)}, "
                f"{format_number(xmax)}] and y in [{format_number(ymin)}, {format_number(ymax)}]",
                point,
            )
        return (x, y)

    def distance(self, distance: Distance | None, default: float) -> float:
        if distance is None:
            return default
        metres = distance.metres
        if not math.isfinite(metres) or metres <= 0.0:
            raise self.error(
                f"the distance after 'within' must be positive and finite, actual value: {distance}",
                distance,
            )
        return metres


def _center(room: tuple[float, ...]) -> XY:
    xmin, ymin, xmax, ymax = room
    return ((xmin + xmax) / 2.0, (ymin + ymax) / 2.0)
