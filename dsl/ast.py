"""The goal language's syntax tree: frozen dataclasses that keep where each node was written, and a printer.

Equality ignores positions (``field(compare=False)``), so ``parse(format_script(s)) == s`` for every
script ``s``; ``str(node)`` prints a node in the language itself.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

Verb = Literal["place", "put", "move", "push"]
Prep = Literal["at", "to", "in"]
Unit = Literal["m", "cm", "mm"]
Coordinate = float | str
"""A coordinate as written: a number, or a word where a number belongs (the compiler rejects it)."""

VERBS: tuple[str, ...] = ("place", "put", "move", "push")
PREPS: tuple[str, ...] = ("at", "to", "in")
UNITS: dict[str, float] = {"m": 1.0, "cm": 100.0, "mm": 1000.0}
"""Units per metre (a division keeps 15 cm exactly 0.15 m)."""

KEYWORDS: frozenset[str] = frozenset(
    {
        "face", "approach", "place", "put", "move", "push", "define", "at", "to", "in", "within",
        "the", "tracker", "concept", "center", "centre", "of", "room", "then",
        "m", "cm", "mm", "metre", "metres", "meter", "meters",
    }
)  # fmt: skip
"""The language's words. A label or place may not be 'the', 'tracker', 'concept' (as an object) or
'the', 'center', 'centre' (as a place); the printer's round trip holds for names that are no keyword."""


def _position() -> int:
    return field(default=0, compare=False, kw_only=True)  # type: ignore[return-value]


def format_number(value: float) -> str:
    """A number in the language's own spelling, the shortest that reads back to the same float.

    >>> format_number(3.0), format_number(0.15), format_number(1e-05)
    ('3', '0.15', '1e-05')
    """
    if math.isinf(value):
        return "1e999" if value > 0 else "-1e999"  # what the parser read to get it
    if value.is_integer() and abs(value) < 1e16:
        return str(int(value)) if value or math.copysign(1.0, value) > 0 else "-0"
    return repr(value)


def _coordinate(value: Coordinate) -> str:
    return value if isinstance(value, str) else format_number(value)


@dataclass(frozen=True)
class Node:
    """A node of the tree: ``line`` and ``column`` (1-based) of its first word, 0 when made by hand."""

    line: int = _position()
    column: int = _position()

    @property
    def where(self) -> tuple[int, int]:
        return (self.line, self.column)


# --- Objects ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class LabelRef(Node):
    """An object named by a concept's label: ``recycle-bin`` (``the`` is optional and not kept)."""

    name: str

    def __str__(self) -> str:
        return self.name


@dataclass(frozen=True)
class TrackerRef(Node):
    """An object named by a tracker: ``tracker 7``."""

    id: int

    def __str__(self) -> str:
        return f"tracker {self.id}"


@dataclass(frozen=True)
class ConceptRef(Node):
    """An object named by a concept's id: ``concept 3``."""

    id: int

    def __str__(self) -> str:
        return f"concept {self.id}"


ObjectRef = LabelRef | TrackerRef | ConceptRef


# --- Places and distances ---------------------------------------------------------------------


@dataclass(frozen=True)
class Center(Node):
    """The centre of the room: ``center``, ``the centre``, ``the center of the room``."""

    def __str__(self) -> str:
        return "center"


@dataclass(frozen=True)
class NamedPlace(Node):
    """A place by name: one of the script's ``define place`` or one the knowledge base knows."""

    name: str

    def __str__(self) -> str:
        return self.name


@dataclass(frozen=True)
class Point(Node):
    """A point of the room frame, m: ``(3, 2)``. ``coordinates_at`` holds each coordinate's (line, column)."""

    x: Coordinate
    y: Coordinate
    coordinates_at: tuple[tuple[int, int], ...] = field(default=(), compare=False, kw_only=True)

    def __str__(self) -> str:
        return f"({_coordinate(self.x)}, {_coordinate(self.y)})"


PlaceRef = Center | NamedPlace | Point


@dataclass(frozen=True)
class Distance(Node):
    """A distance as written: a number and its unit (None: metres, unwritten)."""

    value: float
    unit: Unit | None = None

    @property
    def metres(self) -> float:
        return self.value / UNITS[self.unit or "m"]

    def __str__(self) -> str:
        number = format_number(self.value)
        return number if self.unit is None else f"{number} {self.unit}"


# --- Goals and statements ---------------------------------------------------------------------


@dataclass(frozen=True)
class Face(Node):
    """``face X``: the paper's facing task, angle(tau_X) within 10 of 90."""

    object: ObjectRef

    def __str__(self) -> str:
        return f"face {self.object}"


@dataclass(frozen=True)
class Approach(Node):
    """``approach X [within D]``: dist(tau_X) <= D."""

    object: ObjectRef
    within: Distance | None = None

    def __str__(self) -> str:
        tail = "" if self.within is None else f" within {self.within}"
        return f"approach {self.object}{tail}"


@dataclass(frozen=True)
class Place(Node):
    """``place X at P [within D]`` (or put / move / push, to / in): ||loc(tau_X) - P|| <= D."""

    verb: Verb
    object: ObjectRef
    prep: Prep
    place: PlaceRef
    within: Distance | None = None

    def __str__(self) -> str:
        tail = "" if self.within is None else f" within {self.within}"
        return f"{self.verb} {self.object} {self.prep} {self.place}{tail}"


Goal = Face | Approach | Place


@dataclass(frozen=True)
class Sequence(Node):
    """Goals to achieve one after the other: ``approach X then face X`` (two goals or more)."""

    steps: tuple[Goal, ...]

    def __str__(self) -> str:
        return " then ".join(str(step) for step in self.steps)


@dataclass(frozen=True)
class Define(Node):
    """``define place NAME at (x, y)``: a named place for the sentences after it."""

    name: str
    point: Point

    def __str__(self) -> str:
        return f"define place {self.name} at {self.point}"


Statement = Face | Approach | Place | Sequence | Define


@dataclass(frozen=True)
class Script(Node):
    """A whole text: its statements in order; ``source`` is the text it was parsed from (or '')."""

    statements: tuple[Statement, ...] = ()
    source: str = field(default="", compare=False, repr=False, kw_only=True)

    def __str__(self) -> str:
        return format_script(self)


def format_script(script: Script) -> str:
    """The script in the language, one statement a line; it parses back to an equal script.

    >>> format_script(Script((Face(LabelRef("recycle-bin")),)))
    'face recycle-bin'
    """
    return "\n".join(str(statement) for statement in script.statements)


def format_tree(node: Node, indent: str = "") -> str:
    """The tree as an indented outline with each node's line:column, for people reading the AST."""
    from dataclasses import fields

    at = f" @{node.line}:{node.column}" if node.line else ""
    plain = []
    children: list[tuple[str, Node | tuple[Node, ...]]] = []
    for f in fields(node):
        if not f.compare:
            continue
        value = getattr(node, f.name)
        if isinstance(value, Node) or (
            isinstance(value, tuple) and value and isinstance(value[0], Node)
        ):
            children.append((f.name, value))
        elif value is not None:
            plain.append(f"{f.name}={value!r}")
    lines = [f"{indent}{type(node).__name__}{at}" + (f" {' '.join(plain)}" if plain else "")]
    for name, child in children:
        if isinstance(child, tuple):
            lines.append(f"{indent}  {name}:")
            lines.extend(format_tree(c, indent + "    ") for c in child)
        else:
            lines.append(f"{indent}  {name}:")
            lines.append(format_tree(child, indent + "    "))
    return "\n".join(lines)
